# Component ablation: conjoint rotation only; no consistency loss, so the unlabeled half of each
# batch is loaded but unused and the teacher is an EMA of a supervised student.
# Otherwise the method without its ratio (../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py).
_base_ = ['../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py']

model = dict(seg_consistency_loss=None, feature_consistency_loss=None)
