"""Autocast mixed precision on the CPU (bfloat16, AMX / AVX512-BF16) and on CUDA, behind one optim wrapper.

mmengine's ``AmpOptimWrapper`` asserts a CUDA / NPU / MLU device and always builds a CUDA ``GradScaler``,
so it cannot run the bfloat16 autocast that oneDNN executes on this project's CPUs (AMX makes a ResNet-50
step about twice as fast there). bfloat16 has float32's exponent range and needs no loss scaling; only
float16 (CUDA) does, and this wrapper keeps mmengine's scaler behaviour for it.
"""
from contextlib import contextmanager
from typing import Iterator, Optional, Tuple, Union

import torch
from mmdet3d.registry import OPTIM_WRAPPERS
from mmengine.device import get_device
from mmengine.logging import print_log
from mmengine.optim import OptimWrapper
from mmengine.runner.amp import autocast
from torch import nn

PRECISIONS = ('auto', 'bfloat16', 'float16', 'float32')


def cpu_bfloat16_support() -> Tuple[bool, str]:
    """Whether this CPU runs bfloat16 convolutions natively, and why not when it does not.

    oneDNN emulates bfloat16 on AVX-512 CPUs without the BF16 extensions, which is slower than float32,
    so only AVX512-BF16 or AMX-BF16 count.
    """
    if not torch.backends.mkldnn.is_available():
        return False, 'this build of torch has no oneDNN (mkldnn), which runs bfloat16 on the CPU'
    if torch.cpu._is_amx_tile_supported() or torch.cpu._is_avx512_bf16_supported():
        return True, 'AMX / AVX512-BF16'
    return False, 'this CPU has neither AVX512-BF16 nor AMX-BF16 (bfloat16 would be emulated, slower than float32)'


def resolve_precision(precision: str, device_type: str) -> Tuple[Optional[torch.dtype], str]:
    """The autocast dtype for ``precision`` on ``device_type`` (``None``: float32) and a sentence saying why.

    Args:
        precision: ``'auto'`` (bfloat16 where the hardware has it, else float16 on CUDA, else float32),
            ``'bfloat16'``, ``'float16'`` (CUDA only) or ``'float32'`` (autocast off).
        device_type: ``'cpu'`` or ``'cuda'``.

    Raises:
        ValueError: for an unknown precision, float16 off CUDA, or a device without autocast here.
    """
    if precision not in PRECISIONS:
        raise ValueError(f'MixedPrecisionOptimWrapper.dtype must be one of {PRECISIONS}, got {precision!r}')
    if precision == 'float32':
        return None, 'float32 (mixed precision off)'
    if device_type == 'cpu':
        if precision == 'float16':
            raise ValueError('MixedPrecisionOptimWrapper: float16 autocast needs CUDA (this run is on the CPU); '
                             "use dtype='bfloat16' or 'auto'")
        supported, reason = cpu_bfloat16_support()
        if supported:
            return torch.bfloat16, f'bfloat16 autocast on the CPU ({reason})'
        return None, f'float32: no mixed precision on this machine, {reason}'
    if device_type == 'cuda':
        if precision == 'float16' or (precision == 'auto' and not torch.cuda.is_bf16_supported()):
            return torch.float16, 'float16 autocast on CUDA with a loss scaler'
        if not torch.cuda.is_bf16_supported():
            raise ValueError(f'MixedPrecisionOptimWrapper: {torch.cuda.get_device_name()} has no bfloat16; '
                             "use dtype='float16' or 'auto'")
        return torch.bfloat16, 'bfloat16 autocast on CUDA'
    raise ValueError(f'MixedPrecisionOptimWrapper supports cpu and cuda, got device {device_type!r}')


@OPTIM_WRAPPERS.register_module()
class MixedPrecisionOptimWrapper(OptimWrapper):
    """``OptimWrapper`` whose forward runs under autocast, on the CPU as on CUDA.

    The model's parameters, optimiser state, gradients and the EMA teacher stay float32; autocast runs
    convolutions and matrix products in the low precision. Losses, the view transformers' sampling grids
    and the metric are computed in float32 by the modules themselves.

    Args:
        dtype: ``'auto'``, ``'bfloat16'``, ``'float16'`` (CUDA, with a loss scaler) or ``'float32'``; see
            :func:`resolve_precision`. A CPU without bfloat16 falls back to float32 with one log line.
        loss_scale: float16 only: ``'dynamic'``, an initial scale (float) or ``GradScaler`` keyword arguments.
        device_type: ``'cpu'`` or ``'cuda'``; ``None`` for mmengine's ``get_device()`` (the device the Runner
            puts the model on).
        **kwargs: ``OptimWrapper`` arguments (``optimizer``, ``clip_grad``, ``accumulative_counts``).
    """

    def __init__(self,
                 dtype: str = 'auto',
                 loss_scale: Union[str, float, dict] = 'dynamic',
                 device_type: Optional[str] = None,
                 **kwargs) -> None:
        super().__init__(**kwargs)
        self.device_type = device_type or get_device()
        self.cast_dtype, self.precision_reason = resolve_precision(dtype, self.device_type)
        self._scale_update_param = None
        self.loss_scaler = None
        if self.cast_dtype == torch.float16:
            self.loss_scaler = self._build_loss_scaler(loss_scale)
        print_log(f'MixedPrecisionOptimWrapper: training in {self.precision_reason}', logger='current')

    @property
    def precision(self) -> str:
        """``'bfloat16'``, ``'float16'`` or ``'float32'``: what the forward pass runs in."""
        return 'float32' if self.cast_dtype is None else str(self.cast_dtype).replace('torch.', '')

    def _build_loss_scaler(self, loss_scale: Union[str, float, dict]) -> torch.amp.GradScaler:
        if loss_scale == 'dynamic':
            return torch.amp.GradScaler(self.device_type)
        if isinstance(loss_scale, float):
            self._scale_update_param = loss_scale
            return torch.amp.GradScaler(self.device_type, init_scale=loss_scale)
        if isinstance(loss_scale, dict):
            return torch.amp.GradScaler(self.device_type, **loss_scale)
        raise TypeError(f"MixedPrecisionOptimWrapper.loss_scale must be 'dynamic', a float or a dict, "
                        f'got {loss_scale!r}')

    def backward(self, loss: torch.Tensor, **kwargs) -> None:
        """Back-propagate ``loss`` (scaled first under float16)."""
        if self.loss_scaler is None:
            super().backward(loss, **kwargs)
            return
        self.loss_scaler.scale(loss).backward(**kwargs)
        self._inner_count += 1

    def step(self, **kwargs) -> None:
        """Optimiser step; under float16 gradients are unscaled before clipping and inf steps skipped."""
        if self.loss_scaler is None:
            super().step(**kwargs)
            return
        if self.clip_grad_kwargs:
            self.loss_scaler.unscale_(self.optimizer)
            self._clip_grad()
        self.loss_scaler.step(self.optimizer, **kwargs)
        self.loss_scaler.update(self._scale_update_param)

    def state_dict(self) -> dict:
        """Optimiser state, plus ``loss_scaler`` under float16."""
        state = super().state_dict()
        if self.loss_scaler is not None:
            state['loss_scaler'] = self.loss_scaler.state_dict()
        return state

    def load_state_dict(self, state_dict: dict) -> None:
        """Load optimiser (and loss-scaler) state; a scaler state saved by a float16 run is ignored otherwise."""
        scaler_state = state_dict.pop('loss_scaler', None)
        if scaler_state is not None and self.loss_scaler is not None:
            self.loss_scaler.load_state_dict(scaler_state)
        super().load_state_dict(state_dict)

    @contextmanager
    def autocast(self) -> Iterator[None]:
        """Autocast in this wrapper's precision (a no-op in float32), e.g. for evaluation."""
        with autocast(device_type=self.device_type, dtype=self.cast_dtype, enabled=self.cast_dtype is not None):
            yield

    @contextmanager
    def optim_context(self, model: nn.Module) -> Iterator[None]:
        """Gradient-accumulation context of ``OptimWrapper`` plus autocast for the forward pass."""
        with super().optim_context(model), self.autocast():
            yield
