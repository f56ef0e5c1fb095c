# PON with the stock mmdet ResNet-50: BatchNorm everywhere, statistics and affine frozen at ImageNet values.
_base_ = ['./pon_r50-fpn_8xb4-25e_nus-bevseg.py']

model = dict(
    backbone=dict(
        _delete_=True,
        type='mmdet.ResNet',
        depth=50,
        num_stages=4,
        out_indices=(1, 2, 3),
        style='pytorch',
        norm_cfg=dict(type='BN', requires_grad=False),
        norm_eval=True,
        init_cfg=dict(type='Pretrained', checkpoint='https://download.pytorch.org/models/resnet50-0676ba61.pth')))
