"""ChannelsLastGroupNorm: a drop-in nn.GroupNorm (names, keys, results) for bfloat16 channels-last inputs."""
import pytest
import torch
from mmcv.cnn import build_norm_layer
from mmdet3d.utils import register_all_modules
from torch import nn

from projects.SemiBEVSeg.semibevseg.models.layers import (CONTIGUOUS_MAX_CHANNELS, FLOAT32_MAX_CHANNELS,
                                                          ChannelsLastGroupNorm)
from projects.SemiBEVSeg.semibevseg.models.layers import channels_last_group_norm as group_norm_module
from projects.SemiBEVSeg.semibevseg.models.layers import normalise_add_relu


@pytest.fixture(params=['fused kernel', 'torch kernels'])
def kernel(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a test on the compiled kernel and on the paths used where it cannot be built."""
    if request.param == 'torch kernels':
        monkeypatch.setattr(group_norm_module, 'fused_group_norm_available', lambda: False)
    else:
        request.getfixturevalue('fused_group_norm_kernel')
    return request.param


def test_builds_from_norm_cfg_with_the_group_norm_name_and_keys() -> None:
    register_all_modules(init_default_scope=True)
    name, layer = build_norm_layer(dict(type='ChannelsLastGN', num_groups=4), 16, postfix=1)
    assert name == 'gn1' and isinstance(layer, ChannelsLastGroupNorm) and isinstance(layer, nn.GroupNorm)
    assert set(layer.state_dict()) == set(nn.GroupNorm(4, 16).state_dict())


def _layer_and_reference(channels: int, groups: int) -> tuple:
    """A ChannelsLastGN with non-trivial affine parameters and the nn.GroupNorm holding the same ones."""
    layer = ChannelsLastGroupNorm(channels, groups)
    with torch.no_grad():
        layer.weight.uniform_(0.5, 1.5)
        layer.bias.uniform_(-0.5, 0.5)
    reference = nn.GroupNorm(groups, channels)
    reference.load_state_dict(layer.state_dict())
    return layer, reference


def _backward_both(y: torch.Tensor, y_ref: torch.Tensor) -> None:
    """Back-propagate one random upstream gradient through the bfloat16 output and the float32 reference."""
    upstream = torch.randn_like(y_ref)
    y.backward(upstream.to(torch.bfloat16))
    y_ref.backward(upstream)


# The fused kernel, and each of torch's three paths (contiguous bfloat16, float32 copy, channels-last bfloat16)
# at its edges.
@pytest.mark.parametrize('channels', [
    CONTIGUOUS_MAX_CHANNELS // 2, CONTIGUOUS_MAX_CHANNELS, CONTIGUOUS_MAX_CHANNELS + 8, FLOAT32_MAX_CHANNELS,
    4 * FLOAT32_MAX_CHANNELS
])
def test_bfloat16_channels_last_matches_float32_group_norm_in_value_layout_and_gradients(channels: int,
                                                                                         kernel: str) -> None:
    torch.manual_seed(0)
    layer, reference = _layer_and_reference(channels, 8)
    x = (3 * torch.randn(2, channels, 12, 10) + 1).to(torch.bfloat16).contiguous(memory_format=torch.channels_last)
    x.requires_grad_()
    x_ref = x.detach().float().requires_grad_()
    y = layer(x)
    y_ref = reference(x_ref)
    assert y.dtype == torch.bfloat16 and y.is_contiguous(memory_format=torch.channels_last)
    torch.testing.assert_close(y.float(), y_ref, atol=3e-2, rtol=2e-2)
    _backward_both(y, y_ref)
    torch.testing.assert_close(x.grad.float(), x_ref.grad, atol=3e-2, rtol=5e-2)
    torch.testing.assert_close(layer.weight.grad, reference.weight.grad, atol=0.5, rtol=2e-2)


def test_float32_input_is_plain_group_norm() -> None:
    torch.manual_seed(0)
    layer, reference = ChannelsLastGroupNorm(16, 4), nn.GroupNorm(4, 16)
    reference.load_state_dict(layer.state_dict())
    x = torch.randn(2, 16, 5, 6).contiguous(memory_format=torch.channels_last)
    torch.testing.assert_close(layer(x), reference(x), rtol=0, atol=0)


@pytest.mark.parametrize('with_residual, residual_layout', [(False, torch.channels_last), (True, torch.channels_last),
                                                            (True, torch.contiguous_format)])
def test_normalise_add_relu_matches_relu_of_group_norm_plus_residual(with_residual: bool,
                                                                     residual_layout: torch.memory_format,
                                                                     kernel: str) -> None:
    """The decoder's fused relu(norm(x) + identity): values and the gradients of x, identity, weight and bias.

    A residual in the other layout is not fused but must give the same result.
    """
    torch.manual_seed(1)
    layer, reference = _layer_and_reference(16, 4)
    x = (2 * torch.randn(2, 16, 9, 11) - 1).to(torch.bfloat16).contiguous(memory_format=torch.channels_last)
    residual = torch.randn(2, 16, 9, 11).to(torch.bfloat16).contiguous(memory_format=residual_layout)
    x.requires_grad_()
    residual.requires_grad_(with_residual)
    x_ref = x.detach().float().requires_grad_()
    residual_ref = residual.detach().float().requires_grad_()
    y = normalise_add_relu(layer, x, residual if with_residual else None)
    y_ref = torch.relu(reference(x_ref) + (residual_ref if with_residual else 0))
    assert y.dtype == torch.bfloat16 and y.is_contiguous(memory_format=torch.channels_last)
    assert (y == 0).float().mean() > 0.2  # the ReLU clips a good part of the map
    torch.testing.assert_close(y.float(), y_ref, atol=3e-2, rtol=2e-2)
    _backward_both(y, y_ref)
    torch.testing.assert_close(x.grad.float(), x_ref.grad, atol=3e-2, rtol=5e-2)
    torch.testing.assert_close(layer.weight.grad, reference.weight.grad, atol=0.3, rtol=2e-2)
    torch.testing.assert_close(layer.bias.grad, reference.bias.grad, atol=0.3, rtol=2e-2)
    if with_residual:
        # Where the ReLU clipped, no gradient reaches the identity: exactly zero, not small.
        assert (residual.grad[y == 0] == 0).all()
        torch.testing.assert_close(residual.grad.float(), residual_ref.grad, atol=1e-2, rtol=1e-2)


@pytest.mark.parametrize('norm', [nn.GroupNorm(4, 16), nn.BatchNorm2d(16), ChannelsLastGroupNorm(16, 4)])
def test_normalise_add_relu_on_float32_inputs_is_the_three_torch_ops(norm: nn.Module) -> None:
    torch.manual_seed(2)
    x, residual = torch.randn(2, 16, 5, 6), torch.randn(2, 16, 5, 6)
    expected = torch.relu(norm(x) + residual)
    torch.testing.assert_close(normalise_add_relu(norm, x, residual), expected, rtol=0, atol=0)
    torch.testing.assert_close(normalise_add_relu(norm, x), torch.relu(norm(x)), rtol=0, atol=0)
