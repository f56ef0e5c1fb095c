"""GroupNorm that avoids PyTorch's slow bfloat16 channels-last CPU backward kernel for narrow layers."""
import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS
from torch import nn

# Measured with torch 2.13 on an AMX CPU (one thread, B = 2): the mixed-type (bfloat16 input, float32 affine)
# channels-last GroupNorm backward takes 40-54 ms at 32 or 64 channels x 196 x 200 against 18-35 ms for the
# same layer run in float32, while at 256 and 512 channels the bfloat16 kernel is the faster one (65 vs 229 ms).
FLOAT32_MAX_CHANNELS = 64


@MODELS.register_module('ChannelsLastGN')
class ChannelsLastGroupNorm(nn.GroupNorm):
    """``nn.GroupNorm`` (same parameters, same state-dict keys, same results) with a faster CPU path.

    Under CPU autocast the convolutions before a GroupNorm give it ``bfloat16`` channels-last inputs; for
    layers of at most :data:`FLOAT32_MAX_CHANNELS` channels this layer normalises them in float32 and casts
    the output back, which makes the backward pass about twice as fast there. Any other input (float32,
    CUDA, contiguous, wide layers) goes to ``nn.GroupNorm`` unchanged. Build it with
    ``norm_cfg=dict(type='ChannelsLastGN', num_groups=16)``; mmcv names it ``gn`` like ``nn.GroupNorm``.

    Args:
        num_channels: Channels ``C`` (first: mmcv's ``build_norm_layer`` passes the channel count
            positionally to every norm type but ``'GN'``).
        num_groups: Groups ``C`` is divided into.
        eps: Added to the variance.
        affine: Learn a per-channel scale and shift.
    """

    def __init__(self, num_channels: int, num_groups: int, eps: float = 1e-5, affine: bool = True) -> None:
        super().__init__(num_groups, num_channels, eps=eps, affine=affine)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``B x C x H x W`` -> ``B x C x H x W`` in ``x``'s dtype and memory format."""
        if (x.dtype == torch.bfloat16 and x.device.type == 'cpu' and self.num_channels <= FLOAT32_MAX_CHANNELS
                and x.dim() == 4 and x.is_contiguous(memory_format=torch.channels_last)):
            return F.group_norm(x.float(), self.num_groups, self.weight, self.bias, self.eps).to(x.dtype)
        return super().forward(x)
