"""GroupNorm that avoids PyTorch's slow bfloat16 channels-last CPU kernels for narrow layers."""
import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS
from torch import nn

# Measured with torch 2.13 on an AMX CPU, 2 threads, the protocol's CPU decoder (B = 4, forward + backward
# under bfloat16 autocast): the channels-last GroupNorm kernel is slow for few channels per pixel. Up to
# CONTIGUOUS_MAX_CHANNELS it is faster to reorder the bfloat16 map to the contiguous layout (a 2-byte copy,
# each group then one run of memory) and back; up to FLOAT32_MAX_CHANNELS, to normalise a float32 copy. The
# decoder's forward + backward went 709 -> 563 ms (16 / 32 / 64 / 128-channel layers at 196 x 200 and
# 98 x 100). Wider layers keep the bfloat16 channels-last kernel, the fastest there (an earlier one-thread,
# B = 2 measurement: 65 ms against 229 ms for the float32 copy at 256 and 512 channels).
CONTIGUOUS_MAX_CHANNELS = 32
FLOAT32_MAX_CHANNELS = 64


@MODELS.register_module('ChannelsLastGN')
class ChannelsLastGroupNorm(nn.GroupNorm):
    """``nn.GroupNorm`` (same parameters, same state-dict keys, same results) with a faster CPU path.

    Under CPU autocast the convolutions before a GroupNorm give it ``bfloat16`` channels-last inputs. A layer
    of at most :data:`CONTIGUOUS_MAX_CHANNELS` channels normalises them in the contiguous layout, one of at
    most :data:`FLOAT32_MAX_CHANNELS` in float32; both give the output back in the input's dtype and
    channels-last layout. Any other input (float32, CUDA, contiguous, wide layers) goes to ``nn.GroupNorm``
    unchanged. Build it with ``norm_cfg=dict(type='ChannelsLastGN', num_groups=16)``; mmcv names it ``gn``
    like ``nn.GroupNorm``.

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
            if self.num_channels <= CONTIGUOUS_MAX_CHANNELS:
                normalised = F.group_norm(x.contiguous(), self.num_groups, self.weight, self.bias, self.eps)
                return normalised.contiguous(memory_format=torch.channels_last)
            return F.group_norm(x.float(), self.num_groups, self.weight, self.bias, self.eps).to(x.dtype)
        return super().forward(x)
