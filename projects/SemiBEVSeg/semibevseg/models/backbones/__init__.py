from .group_norm_resnet import GroupNormResNet
from .pretrained_weights import TORCHVISION_URLS, PretrainedWeightsError, resolve_checkpoint

__all__ = ['GroupNormResNet', 'TORCHVISION_URLS', 'PretrainedWeightsError', 'resolve_checkpoint']
