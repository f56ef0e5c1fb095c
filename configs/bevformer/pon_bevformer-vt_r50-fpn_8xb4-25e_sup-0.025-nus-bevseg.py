# The BEVFormer-style view transformer supervised only on the labeled 0.025 subset: the sup-only baseline
# of the paper's 3D-to-2D rows (PON's sup-0.025 config with the view transformer swapped).
_base_ = ['../pon/pon_r50-fpn_8xb4-25e_sup-0.025-nus-bevseg.py', '../_base_/models/bevformer-vt.py']

model = dict(view_transformer=dict(_base_.bevformer_view_transformer, _delete_=True))
