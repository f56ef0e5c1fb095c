# Component ablation: conjoint rotation only; no consistency loss, so the unlabeled half of each
# batch is loaded but unused and the teacher is an EMA of a supervised student.
# Otherwise the method at 20 % labels (../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py);
# the paper reports this row at 5 / 10 / 20 / 40 %.
_base_ = ['../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py']

model = dict(seg_consistency_loss=None, feature_consistency_loss=None)
