# Component ablation: L_sc + conjoint rotation, no L_fc.
# Otherwise the method without its ratio (../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py).
_base_ = ['../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py']

model = dict(feature_consistency_loss=None)
