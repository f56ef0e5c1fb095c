# Component ablation: segmentation consistency only (no L_fc, no conjoint rotation): the sc-fc ablation
# (./sc-fc_pon_r50-fpn_8xb4-25e.py) without L_fc.
_base_ = ['./sc-fc_pon_r50-fpn_8xb4-25e.py']

model = dict(feature_consistency_loss=None)
