"""PON's top-down decoder: bottleneck stages, x2 transposed-conv upsampling, GroupNorm."""
import torch
from torch import nn

from projects.SemiBEVSeg.semibevseg.models.decoders import PONTopDownDecoder


def test_pon_decoder_maps_the_feature_grid_to_the_label_grid() -> None:
    decoder = PONTopDownDecoder()
    assert decoder.out_channels == 256
    assert len(decoder.blocks) == 8
    assert not any(isinstance(m, nn.modules.batchnorm._BatchNorm) for m in decoder.modules())
    assert sum(isinstance(m, nn.ConvTranspose2d) for m in decoder.modules()) == 2  # main path + shortcut
    with torch.no_grad():
        out = decoder(torch.randn(1, 64, 98, 100))
    assert out.shape == (1, 256, 196, 200)


def test_smaller_decoder_keeps_the_architecture() -> None:
    decoder = PONTopDownDecoder(in_channels=32, channels=32, num_blocks=(2, 2), norm_cfg=dict(type='GN', num_groups=8))
    out = decoder(torch.randn(2, 32, 10, 12))
    assert out.shape == (2, 64, 20, 24)
    out.mean().backward()
    assert all(p.grad is not None for p in decoder.parameters())
