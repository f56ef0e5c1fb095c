# PON with a small GroupNorm ResNet-18 (basic blocks: C3-C5 have 128 / 256 / 512 channels).
_base_ = ['./pon_r50-fpn_8xb4-25e_nus-bevseg.py']

model = dict(backbone=dict(depth=18, bn_checkpoint='torchvision://resnet18'), neck=dict(in_channels=[128, 256, 512]))
