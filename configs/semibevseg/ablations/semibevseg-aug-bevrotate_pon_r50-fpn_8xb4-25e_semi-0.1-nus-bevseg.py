# Augmentation comparison: BEVDet-style rotation of the student's BEV feature and its target
# (|angle| <= 35 deg, p 0.5) in place of conjoint rotation.
# Otherwise the method at 10 % labels (../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py).
_base_ = ['../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py']

model = dict(bev_augmentation=dict(_delete_=True, type='BEVSpaceAugmentation', rotate_range=35.0, rotate_prob=0.5))
# ConjointRotation with prob 0 returns every sample untouched (no warp).
conjoint_rotation = dict(_base_.conjoint_rotation, prob=0.0)
train_pipeline = [_base_.load_image, _base_.load_label, conjoint_rotation, _base_.resize, _base_.pack_inputs]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
