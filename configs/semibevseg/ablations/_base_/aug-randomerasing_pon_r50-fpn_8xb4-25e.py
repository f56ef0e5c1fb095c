# Augmentation comparison: mmdet RandomErasing (1-5 patches up to 20 % of the image, p 0.5)
# in place of conjoint rotation, on labeled and unlabeled images.
# Otherwise the method without its ratio (../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py).
_base_ = ['../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py']

random_erasing = dict(
    type='RandomApply', prob=0.5, transforms=[dict(type='mmdet.RandomErasing', n_patches=(1, 5), ratio=(0, 0.2))])
# In place of ConjointRotation.
train_pipeline = [_base_.load_image, _base_.load_label, random_erasing, _base_.resize, _base_.pack_inputs]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
