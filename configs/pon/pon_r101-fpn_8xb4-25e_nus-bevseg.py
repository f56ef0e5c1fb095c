# PON with a GroupNorm ResNet-101 (ImageNet weights from a local torchvision resnet101 checkpoint).
_base_ = ['./pon_r50-fpn_8xb4-25e_nus-bevseg.py']

model = dict(backbone=dict(depth=101, bn_checkpoint='torchvision://resnet101'))
