# The protocol's semi-supervised base: the CPU Semi-BEVseg config
# (configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py: Mean Teacher with its EMA
# hook, L_sc + L_fc under the horizontal flip, conjoint rotation on labeled and unlabeled images, the same
# ResNet-18 PON, losses, optimiser and runtime as the sup-only base) with the protocol's world, input, schedule
# and evaluation (protocol_pon_r18-fpn_256x144_synthetic-3way.py). 2 labeled + 2 unlabeled images per
# iteration: the same labeled images per iteration and the same iterations as sup-only. The teacher is
# evaluated (semi_test_cfg.predict_on='teacher') and selected on (save_best='teacher/mIoU').
_base_ = [
    '../../../semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
    './protocol_pon_r18-fpn_256x144_synthetic-3way.py'
]

data_root = _base_.protocol_data_root
input_size = _base_.protocol_input_size
# The method's training pipeline (conjoint rotation included, before the resize as in the method's config) at
# this input.
resize = dict(_base_.resize, scale=input_size)
train_pipeline = [_base_.load_image, _base_.load_label, _base_.conjoint_rotation, resize, _base_.pack_inputs]
test_pipeline = _base_.protocol_test_pipeline
labeled_dataset = dict(
    _base_.labeled_dataset,
    data_root=data_root,
    ann_file='semibevseg_infos_train_labeled-0.1.json',
    pipeline=train_pipeline)
unlabeled_dataset = dict(
    _base_.unlabeled_dataset,
    data_root=data_root,
    ann_file='semibevseg_infos_train_unlabeled-0.1.json',
    pipeline=train_pipeline)
train_dataloader = dict(
    num_workers=_base_.protocol_num_workers, dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
val_dataloader = _base_.protocol_val_dataloader
test_dataloader = _base_.protocol_test_dataloader

model = dict(segmentor=dict(view_transformer=dict(reference_focal_length=_base_.protocol_reference_focal_length)))

optim_wrapper = _base_.protocol_optim_wrapper
param_scheduler = _base_.protocol_param_scheduler
train_cfg = _base_.protocol_train_cfg
default_hooks = dict(checkpoint=dict(_base_.protocol_checkpoint, save_best='teacher/mIoU'))
