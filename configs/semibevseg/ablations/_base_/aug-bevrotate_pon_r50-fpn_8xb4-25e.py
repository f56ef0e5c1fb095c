# Augmentation comparison: BEVDet-style rotation of the student's BEV feature and its target
# (|angle| <= 35 deg, p 0.5) in place of conjoint rotation: the sc-fc ablation
# (./sc-fc_pon_r50-fpn_8xb4-25e.py, the method with ConjointRotation off) with this
# BEV-space augmentation.
_base_ = ['./sc-fc_pon_r50-fpn_8xb4-25e.py']

model = dict(bev_augmentation=dict(_delete_=True, type='BEVSpaceAugmentation', rotate_range=35.0, rotate_prob=0.5))
