"""PON's top-down network: GroupNorm bottleneck stages on the BEV grid, upsampling by transposed convs."""
from typing import Optional, Sequence

import torch
from mmcv.cnn import build_norm_layer
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from ..layers import normalise_add_relu


class UpsamplingBottleneck(nn.Module):
    """A ResNet bottleneck whose optional x2 upsampling is a transposed convolution.

    mmdet's ``Bottleneck`` only strides down, so PON's upsampling blocks are written here: the 3x3 conv
    becomes a 4x4 stride-2 transposed conv (exact x2 size) and the shortcut a 2x2 stride-2 one.

    Args:
        in_channels: Input channels.
        channels: Bottleneck width; the block outputs ``4 * channels``.
        upsample: Double the spatial size.
        norm_cfg: Normalisation after every conv (PON: GroupNorm(16)).
    """

    expansion = 4

    def __init__(self, in_channels: int, channels: int, upsample: bool, norm_cfg: dict) -> None:
        super().__init__()
        out_channels = channels * self.expansion
        self.conv1 = nn.Conv2d(in_channels, channels, 1, bias=False)
        self.norm1 = build_norm_layer(norm_cfg, channels)[1]
        if upsample:
            self.conv2 = nn.ConvTranspose2d(channels, channels, 4, stride=2, padding=1, bias=False)
        else:
            self.conv2 = nn.Conv2d(channels, channels, 3, padding=1, bias=False)
        self.norm2 = build_norm_layer(norm_cfg, channels)[1]
        self.conv3 = nn.Conv2d(channels, out_channels, 1, bias=False)
        self.norm3 = build_norm_layer(norm_cfg, out_channels)[1]
        self.shortcut = None
        if upsample or in_channels != out_channels:
            conv = (
                nn.ConvTranspose2d(in_channels, out_channels, 2, stride=2, bias=False) if upsample else nn.Conv2d(
                    in_channels, out_channels, 1, bias=False))
            self.shortcut = nn.Sequential(conv, build_norm_layer(norm_cfg, out_channels)[1])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``B x C_in x Z x X`` -> ``B x 4 channels x Z' x X'`` (``Z' = 2 Z`` when upsampling)."""
        identity = x if self.shortcut is None else self.shortcut(x)
        # Norm, residual add and ReLU in one pass where the norm is ChannelsLastGN (the CPU configs).
        out = normalise_add_relu(self.norm1, self.conv1(x))
        out = normalise_add_relu(self.norm2, self.conv2(out))
        return normalise_add_relu(self.norm3, self.conv3(out), identity)


@MODELS.register_module()
class PONTopDownDecoder(BaseModule):
    """Stages of bottlenecks on the BEV feature; each stage halves the width and may upsample x2.

    PON: ``in_channels=64, channels=128, num_blocks=(4, 4), upsample=(False, True)``:
    64 x 98 x 100 -> 512 x 98 x 100 -> 256 x 196 x 200.

    Args:
        in_channels: Channels of the BEV feature.
        channels: Bottleneck width of the first stage (halved in each later stage).
        num_blocks: Blocks per stage.
        upsample: Whether each stage's first block upsamples x2.
        norm_cfg: Normalisation layer config.
        init_cfg: mmengine initialisation config.
    """

    def __init__(self,
                 in_channels: int = 64,
                 channels: int = 128,
                 num_blocks: Sequence[int] = (4, 4),
                 upsample: Sequence[bool] = (False, True),
                 norm_cfg: dict = dict(type='GN', num_groups=16, requires_grad=True),
                 init_cfg: Optional[dict] = None) -> None:
        super().__init__(init_cfg=init_cfg)
        if len(num_blocks) != len(upsample):
            raise ValueError(f'PONTopDownDecoder: num_blocks {list(num_blocks)} and upsample {list(upsample)} '
                             'must have one entry per stage')
        blocks = []
        for stage_blocks, stage_upsample in zip(num_blocks, upsample):
            for index in range(stage_blocks):
                blocks.append(UpsamplingBottleneck(in_channels, channels, stage_upsample and index == 0, norm_cfg))
                in_channels = channels * UpsamplingBottleneck.expansion
            channels //= 2
        self.blocks = nn.Sequential(*blocks)
        self.out_channels = in_channels

    def forward(self, bev_feature: torch.Tensor) -> torch.Tensor:
        """``B x in_channels x Z x X`` -> ``B x out_channels x Z' x X'``."""
        return self.blocks(bev_feature)
