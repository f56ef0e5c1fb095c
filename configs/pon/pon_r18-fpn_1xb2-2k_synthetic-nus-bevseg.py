# PON sized for a 2-core CPU on the synthetic world: the same architecture (GroupNorm ResNet + FPN P3-P7,
# dense-transformer pyramid, GN top-down decoder, Dice head) with a ResNet-18, a 400 x 300 input, half-width
# FPN and a quarter-width decoder; random initialisation (no ImageNet weights offline), Dice + a class-weighted BCE.
# Data: see configs/_base_/datasets/synthetic-nus-bevseg.py. Train: python tools/train.py <this config>.
_base_ = [
    '../_base_/models/pon_r50-fpn.py', '../_base_/datasets/synthetic-nus-bevseg.py',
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

model = dict(
    backbone=dict(depth=18, bn_checkpoint=None),
    neck=dict(in_channels=[128, 256, 512], out_channels=128),
    # The depth bands follow from the focal length of the input (PON: 630 px at 800 wide).
    view_transformer=dict(in_channels=128, reference_focal_length=315.0),
    decoder=dict(channels=32),
    # From scratch, soft Dice alone pushes classes the network cannot localise yet to p -> 1 everywhere and
    # the saturated sigmoid then stops learning them (drivable_area stayed at "everywhere" for 1,000
    # iterations); a class-weighted BCE alongside keeps the probabilities calibrated. It is BCE with the
    # class_weights list of PON's nuscenes.yml (ClassWeightedBCELoss), not PON's training loss (that is
    # PONOccupancyLoss: weights sqrt(1 / prior) and 0.001 x a prior term on invalid cells); kept so the CPU
    # runs stay comparable with the ones already reported.
    head=dict(
        in_channels=64,
        class_priors='nuscenes',
        loss=[dict(type='BEVDiceLoss', use_valid_mask=True), dict(type='ClassWeightedBCELoss')]))

train_dataloader = dict(
    dataset=dict(ann_file='semibevseg_infos_train.json', pipeline=train_pipeline))
val_dataloader = dict(dataset=dict(pipeline=test_pipeline))
test_dataloader = val_dataloader

# bfloat16 autocast where the CPU has AMX / AVX512-BF16 (float32 otherwise; the log says which), see
# docs/results.md for the speed and the float32-vs-bfloat16 accuracy comparison.
optim_wrapper = dict(
    type='MixedPrecisionOptimWrapper', dtype='auto', optimizer=dict(type='Adam', lr=1e-3),
    clip_grad=dict(max_norm=10.0))
param_scheduler = [dict(type='MultiStepLR', by_epoch=False, begin=0, end=2000, milestones=[1500], gamma=0.5)]
train_cfg = dict(type='IterBasedTrainLoop', max_iters=2000, val_interval=500)
val_cfg = dict(type='ValLoop')
test_cfg = dict(type='TestLoop')

default_hooks = dict(
    logger=dict(interval=10),
    checkpoint=dict(by_epoch=False, interval=500, max_keep_ckpts=2, save_last=True, save_best='mIoU',
                    rule='greater'))
log_processor = dict(window_size=10)
