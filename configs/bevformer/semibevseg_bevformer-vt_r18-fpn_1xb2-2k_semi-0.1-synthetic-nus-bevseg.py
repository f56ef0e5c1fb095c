# The CPU-sized synthetic-world Semi-BEVseg (10 % labels) with the BEVFormer-style view transformer (its
# CPU size: 1 m queries, 64 channels, two layers) in place of PON's dense transformers.
_base_ = [
    '../semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py', '../_base_/models/bevformer-vt.py'
]

model = dict(segmentor=dict(view_transformer=dict(_base_.bevformer_view_transformer_cpu, _delete_=True)))
