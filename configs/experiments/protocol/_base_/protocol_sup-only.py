# The protocol's supervised base: the CPU sup-only PON (configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py:
# its model, losses, optimiser and runtime, whatever precision that config trains in) with the protocol's
# world, input, schedule and evaluation (protocol_pon_r18-fpn_256x144_synthetic-3way.py), trained on the
# labeled subset only (2 labeled images per iteration). Methods: sup-only, sup-only-cr (the children).
_base_ = ['../../../pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py', './protocol_pon_r18-fpn_256x144_synthetic-3way.py']

data_root = _base_.protocol_data_root
input_size = _base_.protocol_input_size
bev_grid = _base_.protocol_bev_grid
train_pipeline = [
    dict(type='LoadBEVImage'),
    dict(type='LoadBEVLabel', bev_grid=bev_grid),
    dict(type='Resize3D', scale=input_size, keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]
test_pipeline = train_pipeline

model = dict(view_transformer=dict(reference_focal_length=_base_.protocol_reference_focal_length))

train_dataloader = dict(
    num_workers=_base_.protocol_num_workers,
    dataset=dict(data_root=data_root, ann_file='semibevseg_infos_train_labeled-0.1.json', pipeline=train_pipeline))
val_dataloader = dict(
    num_workers=_base_.protocol_num_workers,
    dataset=dict(data_root=data_root, ann_file='semibevseg_infos_val.json', pipeline=test_pipeline,
                 indices=_base_.protocol_val_indices))
test_dataloader = dict(
    num_workers=_base_.protocol_num_workers,
    dataset=dict(data_root=data_root, ann_file='semibevseg_infos_test.json', pipeline=test_pipeline))

max_iters = _base_.protocol_max_iters
val_interval = _base_.protocol_val_interval
param_scheduler = [dict(type='MultiStepLR', by_epoch=False, begin=0, end=max_iters,
                        milestones=[_base_.protocol_lr_milestone], gamma=0.5)]
train_cfg = dict(type='IterBasedTrainLoop', max_iters=max_iters, val_interval=val_interval)
# A checkpoint at every validation (the resume point of a stopped protocol), the last one and the best on
# the validation scenes.
default_hooks = dict(checkpoint=dict(by_epoch=False, interval=val_interval, max_keep_ckpts=1, save_last=True,
                                     save_best='mIoU', rule='greater'))
