"""bfloat16 autocast on the CPU through the optim wrapper, its float32 fallback and its refusals."""
import pytest
import torch
from mmengine.optim import build_optim_wrapper
from mmengine.registry import DefaultScope
from torch import nn

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the wrapper)
from projects.SemiBEVSeg.semibevseg.engine import MixedPrecisionOptimWrapper, resolve_precision


class TinyNet(nn.Module):

    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv2d(3, 4, 3, padding=1)
        self.norm = nn.GroupNorm(2, 4)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.norm(self.conv(x))


def build(model: nn.Module, **kwargs) -> MixedPrecisionOptimWrapper:
    DefaultScope.get_instance('test-mixed-precision', scope_name='mmdet3d')
    cfg = dict(type='MixedPrecisionOptimWrapper', optimizer=dict(type='Adam', lr=1e-3), device_type='cpu', **kwargs)
    return build_optim_wrapper(model, cfg)


@pytest.fixture
def no_cpu_bfloat16(monkeypatch: pytest.MonkeyPatch) -> None:
    """Pretend to be a CPU without AVX512-BF16 / AMX."""
    monkeypatch.setattr(torch.cpu, '_is_amx_tile_supported', lambda: False)
    monkeypatch.setattr(torch.cpu, '_is_avx512_bf16_supported', lambda: False)


@pytest.fixture
def cpu_bfloat16(monkeypatch: pytest.MonkeyPatch) -> None:
    """Pretend to be a CPU with AMX (autocast itself runs bfloat16 on any CPU, emulated where needed)."""
    monkeypatch.setattr(torch.cpu, '_is_amx_tile_supported', lambda: True)


def test_bfloat16_forward_float32_parameters_and_a_real_update(cpu_bfloat16: None) -> None:
    torch.manual_seed(0)
    model = TinyNet()
    wrapper = build(model)
    assert wrapper.precision == 'bfloat16'
    before = model.conv.weight.detach().clone()
    with wrapper.optim_context(model):
        out = model(torch.randn(2, 3, 8, 8))
    assert model.conv(torch.randn(1, 3, 8, 8)).dtype == torch.float32  # autocast ends with the context
    assert out.dtype == torch.bfloat16
    loss = out.float().square().mean()
    wrapper.update_params(loss)
    assert model.conv.weight.dtype == torch.float32
    assert not torch.equal(model.conv.weight, before)
    assert 'loss_scaler' not in wrapper.state_dict()  # bfloat16 needs no loss scaling


def test_auto_falls_back_to_float32_with_one_log_line_naming_the_reason(no_cpu_bfloat16: None,
                                                                        mmengine_messages: list) -> None:
    wrapper = build(TinyNet())
    assert wrapper.precision == 'float32'
    lines = [message for message in mmengine_messages if message.startswith('MixedPrecisionOptimWrapper:')]
    assert len(lines) == 1 and 'float32' in lines[0] and 'AVX512-BF16' in lines[0] and 'AMX' in lines[0]
    model = TinyNet()
    with wrapper.optim_context(model):
        assert model(torch.randn(1, 3, 8, 8)).dtype == torch.float32


def test_an_explicit_bfloat16_request_also_falls_back_on_such_a_cpu(no_cpu_bfloat16: None) -> None:
    dtype, reason = resolve_precision('bfloat16', 'cpu')
    assert dtype is None and 'neither AVX512-BF16 nor AMX-BF16' in reason


def test_float16_on_the_cpu_and_unknown_precisions_are_refused() -> None:
    with pytest.raises(ValueError, match='float16 autocast needs CUDA'):
        build(TinyNet(), dtype='float16')
    with pytest.raises(ValueError, match="got 'half'"):
        resolve_precision('half', 'cpu')
    with pytest.raises(ValueError, match="got device 'mps'"):
        resolve_precision('auto', 'mps')


def test_float32_is_autocast_off() -> None:
    wrapper = build(TinyNet(), dtype='float32')
    model = TinyNet()
    with wrapper.optim_context(model):
        assert model(torch.randn(1, 3, 8, 8)).dtype == torch.float32


def test_resume_state_round_trips_and_tolerates_a_float16_scaler_state(cpu_bfloat16: None) -> None:
    torch.manual_seed(0)
    model = TinyNet()
    wrapper = build(model)
    with wrapper.optim_context(model):
        loss = model(torch.randn(2, 3, 8, 8)).float().mean()
    wrapper.update_params(loss)
    state = wrapper.state_dict()
    resumed = build(model)
    resumed.load_state_dict(dict(state, loss_scaler={'scale': 65536.0}))
    step = resumed.optimizer.state_dict()['state'][0]['step']
    assert float(step) == 1.0
