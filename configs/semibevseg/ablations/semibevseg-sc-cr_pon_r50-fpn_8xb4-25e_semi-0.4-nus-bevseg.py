# Component ablation: L_sc + conjoint rotation, no L_fc.
# Otherwise the method at 40 % labels (../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.4-nus-bevseg.py);
# the paper reports this row at 5 / 10 / 20 / 40 %.
_base_ = ['../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.4-nus-bevseg.py']

model = dict(feature_consistency_loss=None)
