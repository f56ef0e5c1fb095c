# PON sized for a 2-core CPU on the synthetic world: the CPU model (../_base_/models/pon-cpu_r18-fpn.py:
# ResNet-18, half-width FPN, quarter-width decoder, random init, Dice + a class-weighted BCE) at a 400 x 300
# input, with the CPU schedule (../_base_/schedules/cpu-adam-lr1e-3_2k.py).
# Data: see configs/_base_/datasets/synthetic-nus-bevseg.py. Train: python tools/train.py <this config>.
_base_ = [
    '../_base_/models/pon_r50-fpn.py', '../_base_/models/pon-cpu_r18-fpn.py',
    '../_base_/datasets/synthetic-nus-bevseg.py', '../_base_/schedules/cpu-adam-lr1e-3_2k.py',
    '../_base_/default_runtime.py'
]

input_size = (400, 300)  # (W, H): fx of a 1600-wide nuScenes-like camera becomes ~316 px
train_pipeline = [
    dict(type='LoadBEVImage'),
    dict(type='LoadBEVLabel', bev_grid={{_base_.bev_grid}}),
    dict(type='Resize3D', scale=input_size, keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]
test_pipeline = train_pipeline

model = _base_.pon_cpu_r18_fpn

train_dataloader = dict(dataset=dict(ann_file='semibevseg_infos_train.json', pipeline=train_pipeline))
val_dataloader = dict(dataset=dict(pipeline=test_pipeline))
test_dataloader = val_dataloader

optim_wrapper = _base_.cpu_optim_wrapper
param_scheduler = _base_.cpu_param_scheduler
train_cfg = dict(_base_.cpu_train_cfg, type='IterBasedTrainLoop')
val_cfg = dict(type='ValLoop')
test_cfg = dict(type='TestLoop')

default_hooks = dict(
    logger=dict(interval=10),
    checkpoint=dict(
        by_epoch=False,
        interval=_base_.cpu_val_interval,
        max_keep_ckpts=2,
        save_last=True,
        save_best='mIoU',
        rule='greater'))
log_processor = dict(window_size=10)
