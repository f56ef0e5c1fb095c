# Semi-BEVseg at 0.2 labels with the BEVFormer-style view transformer in place of PON's dense
# transformers (the paper's 3D-to-2D rows): everything else as in the PON semi-0.2 config.
_base_ = ['../semibevseg/semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py', '../_base_/models/bevformer-vt.py']

model = dict(segmentor=dict(view_transformer=dict(_base_.bevformer_view_transformer, _delete_=True)))
