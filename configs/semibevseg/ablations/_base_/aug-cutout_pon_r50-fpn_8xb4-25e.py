# Augmentation comparison: mmdet CutOut (1-5 holes of 5-20 % of the image side, p 0.5) in place
# of conjoint rotation, on labeled and unlabeled images.
# Otherwise the method without its ratio (../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py).
_base_ = ['../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py']

cutout = dict(
    type='RandomApply',
    prob=0.5,
    transforms=[
        dict(type='mmdet.CutOut', n_holes=(1, 5), cutout_ratio=[(0.05, 0.05), (0.1, 0.1), (0.15, 0.15), (0.2, 0.2)])
    ])
# In place of ConjointRotation.
train_pipeline = [_base_.load_image, _base_.load_label, cutout, _base_.resize, _base_.pack_inputs]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
