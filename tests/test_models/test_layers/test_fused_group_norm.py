"""The compiled channels-last bfloat16 GroupNorm: nn.GroupNorm's values and gradients at every shape it gets."""
import pytest
import torch
from torch import nn

from projects.SemiBEVSeg.semibevseg.models.layers import ChannelsLastGroupNorm, FusedChannelsLastGroupNorm
from projects.SemiBEVSeg.semibevseg.models.layers import fused_group_norm as fused_module
from projects.SemiBEVSeg.semibevseg.models.layers import fused_group_norm_available

# Skipped only where no C++ compiler exists; where one does, a kernel that fails to build fails these tests.
pytestmark = pytest.mark.usefixtures('fused_group_norm_kernel')


def test_the_kernel_builds_where_a_compiler_exists() -> None:
    assert fused_group_norm_available()


def _bf16_channels_last(x: torch.Tensor) -> torch.Tensor:
    return x.to(torch.bfloat16).contiguous(memory_format=torch.channels_last)


def _compare(batch: int,
             channels: int,
             groups: int,
             height: int,
             width: int,
             upstream_layout=torch.channels_last,
             affine: bool = True) -> None:
    torch.manual_seed(channels + height)
    layer = ChannelsLastGroupNorm(channels, groups, affine=affine)
    reference = nn.GroupNorm(groups, channels, affine=affine)
    if affine:
        with torch.no_grad():
            layer.weight.uniform_(0.5, 1.5)
            layer.bias.uniform_(-0.5, 0.5)
        reference.load_state_dict(layer.state_dict())
    x = _bf16_channels_last(3 * torch.randn(batch, channels, height, width) + 2).requires_grad_()
    x_ref = x.detach().float().requires_grad_()
    y, y_ref = layer(x), reference(x_ref)
    assert y.dtype == torch.bfloat16 and y.is_contiguous(memory_format=torch.channels_last)
    torch.testing.assert_close(y.float(), y_ref, atol=3e-2, rtol=2e-2)
    upstream = torch.randn_like(y_ref)
    y.backward(upstream.to(torch.bfloat16).contiguous(memory_format=upstream_layout))
    y_ref.backward(upstream)
    assert x.grad.dtype == torch.bfloat16 and x.grad.is_contiguous(memory_format=torch.channels_last)
    torch.testing.assert_close(x.grad.float(), x_ref.grad, atol=3e-2, rtol=5e-2)
    if affine:
        assert layer.weight.grad.dtype == torch.float32
        torch.testing.assert_close(layer.weight.grad, reference.weight.grad, atol=0.5, rtol=2e-2)
        torch.testing.assert_close(layer.bias.grad, reference.bias.grad, atol=0.5, rtol=2e-2)


@pytest.mark.parametrize(
    'batch, channels, groups, height, width',
    [
        (2, 16, 16, 196, 200),  # the decoder's 16-channel layers: one channel per group
        (2, 64, 16, 49, 50),
        (1, 32, 1, 7, 9),  # one group: layer norm over C, H, W
        (3, 24, 6, 1, 1),  # one pixel: fewer pixels than the kernel's work chunks
        (2, 8, 4, 3, 5),  # 15 pixels: chunks of unequal size
    ])
def test_matches_group_norm_in_value_gradient_dtype_and_layout(batch: int, channels: int, groups: int, height: int,
                                                               width: int) -> None:
    _compare(batch, channels, groups, height, width)


def test_a_contiguous_upstream_gradient_gives_the_same_input_gradient() -> None:
    """Autograd may hand the backward a gradient in the other layout; it is reordered, not misread."""
    _compare(2, 16, 4, 10, 12, upstream_layout=torch.contiguous_format)


def test_without_affine_parameters() -> None:
    _compare(2, 16, 4, 6, 7, affine=False)


def test_large_mean_keeps_the_variance_exact() -> None:
    """Sums of x and x^2 in float32 lose a small variance under a large mean; the result must not."""
    layer, reference = ChannelsLastGroupNorm(8, 2), nn.GroupNorm(2, 8)
    reference.load_state_dict(layer.state_dict())
    torch.manual_seed(0)
    x = _bf16_channels_last(torch.randn(2, 8, 64, 64) + 40)
    torch.testing.assert_close(layer(x).float(), reference(x.float()), atol=0.1, rtol=0.05)


def test_nan_stays_in_its_group() -> None:
    layer = ChannelsLastGroupNorm(8, 2)
    x = torch.randn(1, 8, 4, 4)
    x[0, 1, 2, 3] = float('nan')
    y = layer(_bf16_channels_last(x))
    assert torch.isnan(y[0, :4]).all() and torch.isfinite(y[0, 4:]).all()


def test_runs_under_inference_mode_like_the_teacher() -> None:
    layer = ChannelsLastGroupNorm(16, 4)
    x = _bf16_channels_last(torch.randn(2, 16, 9, 11))
    residual = _bf16_channels_last(torch.randn(2, 16, 9, 11))
    with torch.inference_mode():
        y = layer(x)
        y_fused = layer(x, residual=residual, relu=True)
    expected = nn.functional.group_norm(x.float(), 4, layer.weight, layer.bias)
    torch.testing.assert_close(y.float(), expected, atol=3e-2, rtol=2e-2)
    torch.testing.assert_close(y_fused.float(), torch.relu(expected + residual.float()), atol=3e-2, rtol=2e-2)


def test_bad_input_is_named() -> None:
    with pytest.raises(RuntimeError, match='channels-last'):
        FusedChannelsLastGroupNorm.apply(
            torch.randn(1, 4, 3, 3).to(torch.bfloat16), torch.ones(4), torch.zeros(4), 2, 1e-5)
    with pytest.raises(RuntimeError, match='not divisible by groups'):
        FusedChannelsLastGroupNorm.apply(
            _bf16_channels_last(torch.randn(1, 6, 3, 3)), torch.ones(6), torch.zeros(6), 4, 1e-5)


def test_a_failed_build_warns_once_and_leaves_torch_kernels(monkeypatch: pytest.MonkeyPatch,
                                                            mmengine_messages: list) -> None:
    import torch.utils.cpp_extension

    def fail(*args, **kwargs):
        raise RuntimeError('Error building extension: c++: command not found')

    monkeypatch.setattr(fused_module, '_state', dict(tried=False, module=None))
    monkeypatch.setattr(torch.utils.cpp_extension, 'load', fail)
    assert not fused_group_norm_available() and not fused_group_norm_available()
    messages = [message for message in mmengine_messages if 'fused GroupNorm kernel' in message]
    assert len(messages) == 1 and 'command not found' in messages[0] and fused_module.SOURCE in messages[0]
    layer, reference = ChannelsLastGroupNorm(16, 4), nn.GroupNorm(4, 16)
    reference.load_state_dict(layer.state_dict())
    x = _bf16_channels_last(torch.randn(2, 16, 5, 6))
    torch.testing.assert_close(layer(x).float(), reference(x.float()), atol=3e-2, rtol=2e-2)


@pytest.mark.parametrize('capability, flag', [('AVX512', '-mavx512bw'), ('AVX2', '-mavx2'), ('DEFAULT', None)])
def test_builds_one_extension_per_cpu_capability_with_its_instruction_set(capability: str, flag: str,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """A kernel built for AVX-512 must never load on an AVX2 machine sharing the cache: names differ per level."""
    import torch.utils.cpp_extension
    builds = []
    monkeypatch.setattr(fused_module, '_state', dict(tried=False, module=None))
    monkeypatch.setattr(torch.backends.cpu, 'get_cpu_capability', lambda: capability)
    monkeypatch.setattr(torch.utils.cpp_extension, 'load', lambda name, sources, **kwargs: builds.append(
        (name, kwargs['extra_cflags'])) or object())
    assert fused_group_norm_available()
    (name, flags), = builds
    assert name == f'{fused_module.EXTENSION_NAME}_{capability.lower()}'
    assert '-O3' in flags and (flag in flags if flag else not any(f.startswith('-mavx') for f in flags))
