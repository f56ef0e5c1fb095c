# Augmentation comparison: BEVDet-style mirror x -> -x of the student's BEV feature and its target
# (p 0.5) in place of conjoint rotation: the sc-fc ablation (./sc-fc_pon_r50-fpn_8xb4-25e.py,
# the method with ConjointRotation off) with this BEV-space augmentation.
_base_ = ['./sc-fc_pon_r50-fpn_8xb4-25e.py']

model = dict(bev_augmentation=dict(_delete_=True, type='BEVSpaceAugmentation', flip_prob=0.5))
