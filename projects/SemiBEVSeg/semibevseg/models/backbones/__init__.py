from .group_norm_resnet import GroupNormResNet

__all__ = ['GroupNormResNet']
