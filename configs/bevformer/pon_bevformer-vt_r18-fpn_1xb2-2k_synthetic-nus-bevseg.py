# The CPU-sized synthetic-world PON with the BEVFormer-style view transformer (its CPU size: 1 m queries,
# 64 channels, two layers) in place of the dense transformers.
_base_ = ['../pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py', '../_base_/models/bevformer-vt.py']

model = dict(view_transformer=dict(_base_.bevformer_view_transformer_cpu, _delete_=True))
