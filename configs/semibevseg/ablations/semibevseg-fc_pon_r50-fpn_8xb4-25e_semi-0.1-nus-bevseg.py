# Component ablation: BEV-feature consistency only (no L_sc, no conjoint rotation): the sc-fc ablation at
# 10 % labels (./semibevseg-sc-fc_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py) without L_sc.
_base_ = ['./semibevseg-sc-fc_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py']

model = dict(seg_consistency_loss=None)
