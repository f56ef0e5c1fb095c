# Semi-BEVseg sized for a 2-core CPU on the synthetic world at 10 % labels: the method of
# semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py with the CPU model and schedule of
# configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py (../_base_/models/pon-cpu_r18-fpn.py at a 400 x 300
# input; ../_base_/schedules/cpu-adam-lr1e-3_2k.py: 2,000 iterations, Adam 1e-3, x0.5 at 1,500),
# so the two compare at equal iterations and equal labeled images per iteration. "1xb2": 2 labeled + 2
# unlabeled images per iteration. This is not 25 epochs over the unlabeled set (576 synthetic unlabeled
# images would make that 7,200 iterations); it is the CPU-sized comparison.
# Data: configs/_base_/datasets/synthetic-nus-bevseg.py, then tools/misc/split_labeled.py --ratios 0.1.
_base_ = [
    './semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py', '../_base_/models/pon-cpu_r18-fpn.py',
    '../_base_/schedules/cpu-adam-lr1e-3_2k.py'
]

data_root = 'data/synthetic-nuscenes/'
batch_size = 4
input_size = (400, 300)

resize = dict(_base_.resize, scale=input_size)
train_pipeline = [_base_.load_image, _base_.load_label, _base_.conjoint_rotation, resize, _base_.pack_inputs]
test_pipeline = [
    dict(type='LoadBEVImage'),
    dict(type='LoadBEVLabel', bev_grid=_base_.bev_grid),
    dict(type='Resize3D', scale=input_size, keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]
labeled_dataset = dict(_base_.labeled_dataset, data_root=data_root, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, data_root=data_root, pipeline=train_pipeline)
train_dataloader = dict(
    batch_size=batch_size,
    num_workers=2,
    sampler=dict(batch_size=batch_size),
    dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
val_dataloader = dict(batch_size=2, num_workers=2, dataset=dict(data_root=data_root, pipeline=test_pipeline))
test_dataloader = val_dataloader

# The CPU sup-only config's model and losses, so the two compare.
model = dict(segmentor=_base_.pon_cpu_r18_fpn)

optim_wrapper = _base_.cpu_optim_wrapper
param_scheduler = _base_.cpu_param_scheduler
train_cfg = _base_.cpu_train_cfg
default_hooks = dict(logger=dict(interval=10), checkpoint=dict(interval=_base_.cpu_val_interval, max_keep_ckpts=2))
log_processor = dict(window_size=10)

# The reference's EMA ramp (running mean of the student first), with its ceiling scaled to the short CPU
# schedule: at 0.999 the teacher would average the last ~1,000 of 2,000 iterations (half the run, across the
# lr step); at 0.99 it averages the last ~100, the same fraction of this run as 0.999 is of a long one.
custom_hooks = [dict(type='EMAWarmupMeanTeacherHook', max_decay=0.99, interval=1, skip_buffer=False)]
