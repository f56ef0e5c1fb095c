# Augmentation comparison: BEVDet-style rotation of the student's BEV feature and its target
# (|angle| <= 35 deg, p 0.5) in place of conjoint rotation.
# Otherwise the method at 20 % labels (../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py);
# the paper runs this ablation at 20 %.
_base_ = ['../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py']

model = dict(bev_augmentation=dict(
    _delete_=True, type='BEVSpaceAugmentation', rotate_range=35.0, rotate_prob=0.5))
# ConjointRotation (selected by type) with prob 0 returns every sample untouched (no warp).
train_pipeline = [dict(step, prob=0.0) if step['type'] == 'ConjointRotation' else step
                  for step in _base_.train_pipeline]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
