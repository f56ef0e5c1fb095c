# PON's backbone, neck, decoder and head with the BEVFormer-style view transformer in place of the
# dense-transformer pyramid, fully supervised on all labeled training images (100 %).
_base_ = ['../pon/pon_r50-fpn_8xb4-25e_nus-bevseg.py', '../_base_/models/bevformer-vt.py']

model = dict(view_transformer=dict(_base_.bevformer_view_transformer, _delete_=True))
