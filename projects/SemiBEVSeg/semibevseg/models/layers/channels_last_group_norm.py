"""GroupNorm that avoids PyTorch's slow bfloat16 channels-last CPU kernels, and fuses a residual add and ReLU."""
from typing import Optional

import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS
from torch import nn

from .fused_group_norm import FusedChannelsLastGroupNorm, fused_group_norm_available

# Where the compiled kernel (fused_group_norm.py) cannot be built, torch's kernels are used as follows.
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

    Under CPU autocast the convolutions before a GroupNorm give it ``bfloat16`` channels-last inputs. These
    go to the compiled kernel of :mod:`.fused_group_norm` (two passes over memory each way, in the
    channels-last layout; 2-4x faster than the best of torch's paths on the decoder's maps). Without it, a
    layer of at most :data:`CONTIGUOUS_MAX_CHANNELS` channels normalises them in the contiguous layout, one
    of at most :data:`FLOAT32_MAX_CHANNELS` in float32. Either way the output has the input's dtype and
    channels-last layout. Any other input (float32, CUDA, contiguous) goes to ``nn.GroupNorm`` unchanged.
    Build it with ``norm_cfg=dict(type='ChannelsLastGN', num_groups=16)``; mmcv names it ``gn`` like
    ``nn.GroupNorm``.

    Args:
        num_channels: Channels ``C`` (first: mmcv's ``build_norm_layer`` passes the channel count
            positionally to every norm type but ``'GN'``).
        num_groups: Groups ``C`` is divided into.
        eps: Added to the variance.
        affine: Learn a per-channel scale and shift.
    """

    def __init__(self, num_channels: int, num_groups: int, eps: float = 1e-5, affine: bool = True) -> None:
        super().__init__(num_groups, num_channels, eps=eps, affine=affine)

    def forward(self, x: torch.Tensor, residual: Optional[torch.Tensor] = None, relu: bool = False) -> torch.Tensor:
        """``act(GroupNorm(x) [+ residual])``: ``B x C x H x W`` -> ``B x C x H x W`` in ``x``'s dtype and layout.

        Args:
            x: The map to normalise.
            residual: Added after the normalisation (a ResNet block's identity), ``B x C x H x W``.
            relu: Apply a ReLU last. On the compiled kernel's inputs the add and the ReLU happen in its own
                pass over the map (one pass fewer each forward, the ReLU's mask pass fewer backward).
        """
        if (x.dtype == torch.bfloat16 and x.device.type == 'cpu' and x.dim() == 4
                and x.is_contiguous(memory_format=torch.channels_last)):
            if fused_group_norm_available() and (residual is None or _is_like(residual, x)):
                weight = self.weight if self.affine else torch.ones(self.num_channels)
                bias = self.bias if self.affine else torch.zeros(self.num_channels)
                return FusedChannelsLastGroupNorm.apply(x, weight, bias, self.num_groups, self.eps, residual, relu)
            normalised = self._torch_kernels_channels_last(x)
        else:
            normalised = super().forward(x)
        return _add_and_activate(normalised, residual, relu)

    def _torch_kernels_channels_last(self, x: torch.Tensor) -> torch.Tensor:
        """Without the compiled kernel: the fastest of torch's paths for a bfloat16 channels-last map."""
        if self.num_channels > FLOAT32_MAX_CHANNELS:
            return super().forward(x)
        if self.num_channels <= CONTIGUOUS_MAX_CHANNELS:
            normalised = F.group_norm(x.contiguous(), self.num_groups, self.weight, self.bias, self.eps)
            return normalised.contiguous(memory_format=torch.channels_last)
        return F.group_norm(x.float(), self.num_groups, self.weight, self.bias, self.eps).to(x.dtype)


def _add_and_activate(normalised: torch.Tensor, residual: Optional[torch.Tensor], relu: bool) -> torch.Tensor:
    """``act(normalised [+ residual])`` in torch's ops, where no fused kernel runs."""
    if residual is not None:
        normalised = normalised + residual
    return F.relu(normalised, inplace=True) if relu else normalised


def _is_like(residual: torch.Tensor, x: torch.Tensor) -> bool:
    """Whether the kernel can add ``residual`` to ``x``'s map as it is (same shape, dtype, device and layout)."""
    return (residual.shape == x.shape and residual.dtype == x.dtype and residual.device == x.device
            and residual.is_contiguous(memory_format=torch.channels_last))


def normalise_add_relu(norm: nn.Module, x: torch.Tensor, residual: Optional[torch.Tensor] = None) -> torch.Tensor:
    """``relu(norm(x) [+ residual])`` for any norm layer; one fused pass where ``norm`` is a ChannelsLastGN.

    Args:
        norm: The norm layer (``nn.GroupNorm``, ``ChannelsLastGN``, BatchNorm, ...).
        x: ``B x C x H x W`` map to normalise.
        residual: ``B x C x H x W`` map added before the ReLU, or None.

    Returns:
        ``B x C x H x W``.
    """
    if isinstance(norm, ChannelsLastGroupNorm):
        return norm(x, residual=residual, relu=True)
    return _add_and_activate(norm(x), residual, relu=True)
