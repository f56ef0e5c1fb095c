# Conjoint rotation with reflected border instead of replicate.
# Otherwise the method without its ratio (../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py).
_base_ = ['../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py']

conjoint_rotation = dict(_base_.conjoint_rotation, border_mode='reflect')
train_pipeline = [_base_.load_image, _base_.load_label, conjoint_rotation, _base_.resize, _base_.pack_inputs]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
