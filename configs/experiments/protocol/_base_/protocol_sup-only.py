# The protocol's supervised base: the CPU sup-only PON (configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py:
# its model, losses, optimiser and runtime, whatever precision that config trains in) with the protocol's
# world, input, schedule and evaluation (protocol_pon_r18-fpn_256x144_synthetic-3way.py), trained on the
# labeled subset only (2 labeled images per iteration). Methods: sup-only, sup-only-cr (the children).
_base_ = [
    '../../../pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py', './protocol_pon_r18-fpn_256x144_synthetic-3way.py'
]

data_root = _base_.protocol_data_root
input_size = _base_.protocol_input_size
test_pipeline = _base_.protocol_test_pipeline
train_pipeline = test_pipeline

model = dict(view_transformer=dict(reference_focal_length=_base_.protocol_reference_focal_length))

train_dataloader = dict(
    num_workers=_base_.protocol_num_workers,
    dataset=dict(data_root=data_root, ann_file='semibevseg_infos_train_labeled-0.1.json', pipeline=train_pipeline))
val_dataloader = _base_.protocol_val_dataloader
test_dataloader = _base_.protocol_test_dataloader

optim_wrapper = _base_.protocol_optim_wrapper
param_scheduler = _base_.protocol_param_scheduler
train_cfg = dict(_base_.protocol_train_cfg, type='IterBasedTrainLoop')
default_hooks = dict(checkpoint=dict(_base_.protocol_checkpoint, save_best='mIoU'))
