# PON with the stock mmdet ResNet-50 (PON's ResNet-50 layout, resnet50_layout of ../_base_/models/pon_r50-fpn.py):
# BatchNorm everywhere, statistics and affine frozen at ImageNet values.
_base_ = ['./pon_r50-fpn_8xb4-25e_nus-bevseg.py']

model = dict(
    backbone=dict(
        _base_.resnet50_layout,
        _delete_=True,
        type='mmdet.ResNet',
        norm_cfg=dict(type='BN', requires_grad=False),
        norm_eval=True,
        init_cfg=dict(type='Pretrained', checkpoint='https://download.pytorch.org/models/resnet50-0676ba61.pth')))
