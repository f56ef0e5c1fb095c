"""PON's top-down decoder: bottleneck stages, x2 transposed-conv upsampling, GroupNorm."""
import pytest
import torch
from mmdet3d.utils import register_all_modules
from torch import nn

from projects.SemiBEVSeg.semibevseg.models.decoders import PONTopDownDecoder
from projects.SemiBEVSeg.semibevseg.models.layers import FusedChannelsLastGroupNorm
from projects.SemiBEVSeg.semibevseg.models.layers import channels_last_group_norm as group_norm_module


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


def _bfloat16_errors(norm_cfg: dict) -> tuple:
    """Relative error of the output and of each parameter's gradient of a bfloat16 channels-last decoder.

    Against the float32 decoder with torch's GroupNorm; errors are norms of the difference over the reference's.
    """
    torch.manual_seed(0)
    decoder = PONTopDownDecoder(in_channels=16, channels=16, num_blocks=(2, 2), norm_cfg=norm_cfg)
    reference = PONTopDownDecoder(
        in_channels=16, channels=16, num_blocks=(2, 2), norm_cfg=dict(type='GN', num_groups=4))
    reference.load_state_dict(decoder.state_dict())
    decoder = decoder.to(memory_format=torch.channels_last)
    x = torch.randn(2, 16, 10, 12)
    with torch.autocast('cpu', dtype=torch.bfloat16):
        out = decoder(x.contiguous(memory_format=torch.channels_last))
    expected = reference(x)
    assert out.dtype == torch.bfloat16 and out.is_contiguous(memory_format=torch.channels_last)
    output_error = ((out.float() - expected).norm() / expected.norm()).item()
    out.float().square().mean().backward()
    expected.square().mean().backward()
    return output_error, tuple(
        ((parameter.grad - reference_parameter.grad).norm() / reference_parameter.grad.norm()).item()
        for parameter, reference_parameter in zip(decoder.parameters(), reference.parameters()))


@pytest.mark.usefixtures('fused_group_norm_kernel')
def test_bfloat16_decoder_with_fused_norms_is_as_accurate_as_torch_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    """The CPU configs' decoder (ChannelsLastGN, bfloat16 autocast, channels-last) computes the float32 decoder.

    Every norm runs fused with its ReLU, and each block's last one with the residual add too; its gradients are
    as close to float32's as those of torch's own bfloat16 kernels (a wrong ReLU mask or a lost residual
    gradient would be off by far more: bfloat16 alone is 5-17 % at this depth from a random initialisation).
    """
    register_all_modules(init_default_scope=True)
    norm_cfg = dict(type='ChannelsLastGN', num_groups=4)
    fused_calls = []
    apply = FusedChannelsLastGroupNorm.apply
    with monkeypatch.context() as patch:
        patch.setattr(FusedChannelsLastGroupNorm, 'apply', lambda *args: fused_calls.append(
            (args[5] is not None, args[6])) or apply(*args))
        fused_output_error, fused_errors = _bfloat16_errors(norm_cfg)
    # 4 blocks x 3 norms with their ReLU (the last one with the identity added); the 2 shortcut norms plain.
    assert sorted(fused_calls) == [(False, False)] * 2 + [(False, True)] * 8 + [(True, True)] * 4
    monkeypatch.setattr(group_norm_module, 'fused_group_norm_available', lambda: False)
    torch_output_error, torch_errors = _bfloat16_errors(norm_cfg)
    # Compared with torch's own bfloat16 kernels on the same CPU, whose rounding differs by CPU (AMX, emulated).
    assert fused_output_error < 1.25 * torch_output_error + 0.002, (fused_output_error, torch_output_error)
    assert fused_output_error < 0.02, fused_output_error
    for index, (fused_error, torch_error) in enumerate(zip(fused_errors, torch_errors)):
        assert fused_error < 1.25 * torch_error + 0.02, (index, fused_error, torch_error)
