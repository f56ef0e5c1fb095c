"""The compiled channels-last bfloat16 GroupNorm (``csrc/channels_last_group_norm.cpp``) and its autograd.

The C++ source is compiled on first use with ``torch.utils.cpp_extension.load`` (about 30 s on 2 cores,
cached per machine under ``TORCH_EXTENSIONS_DIR``, default ``~/.cache/torch_extensions``; recompiled only when
the source or torch changes), for the vector instructions torch's own kernels use on this CPU (one build per
level, so a home directory shared by different machines never runs one built for a wider CPU). Where it
cannot be built (no C++ compiler), :func:`fused_group_norm_available` is ``False`` after one warning that names
the reason, and :class:`ChannelsLastGroupNorm` keeps torch's kernels.
"""
import logging
import os.path as osp
import threading
from types import ModuleType
from typing import Optional, Tuple

import torch
from mmengine.logging import print_log
from torch.autograd.function import once_differentiable

SOURCE = osp.join(osp.dirname(osp.abspath(__file__)), 'csrc', 'channels_last_group_norm.cpp')
EXTENSION_NAME = 'semibevseg_channels_last_group_norm'
# torch's CPU capability -> the compiler flags of its instruction set (torch requires the same extensions for
# it). Plain -O3 targets baseline x86-64 (SSE2): AVX-512 makes the kernel's passes about 2x faster (on an AMX
# Xeon, 2 x 64 x 196 x 200 map: forward 3.9 -> 1.7 ms, backward 2.9 -> 1.8 ms).
CAPABILITY_FLAGS = {
    'AVX512': ['-mavx512f', '-mavx512bw', '-mavx512vl', '-mavx512dq', '-mfma'],
    'AVX2': ['-mavx2', '-mfma'],
}

_lock = threading.Lock()
_state = dict(tried=False, module=None)


def load_fused_group_norm() -> Optional[ModuleType]:
    """The compiled module (``forward`` / ``backward``), or ``None`` if it cannot be built (warned once)."""
    # Every GroupNorm forward and backward asks: after the first answer, no lock on that path.
    if _state['tried']:
        return _state['module']
    with _lock:
        if not _state['tried']:
            _state['tried'] = True
            try:
                from torch.utils.cpp_extension import load
                capability = torch.backends.cpu.get_cpu_capability()
                _state['module'] = load(
                    f'{EXTENSION_NAME}_{capability.lower()}', [SOURCE],
                    extra_cflags=['-O3', '-fopenmp'] + CAPABILITY_FLAGS.get(capability, []),
                    extra_ldflags=['-fopenmp'],
                    verbose=False)
                print_log(
                    f'ChannelsLastGN: fused channels-last bfloat16 GroupNorm kernel loaded ({capability})',
                    logger='current')
            except Exception as error:  # any build failure: keep torch's kernels, say why once
                print_log(
                    f'ChannelsLastGN: the fused GroupNorm kernel ({SOURCE}) could not be built, using torch\'s '
                    f'GroupNorm kernels instead: {type(error).__name__}: {str(error).strip()[-500:]}',
                    logger='current',
                    level=logging.WARNING)
        return _state['module']


def fused_group_norm_available() -> bool:
    """Whether the compiled kernel is (or can be) loaded on this machine."""
    return load_fused_group_norm() is not None


class FusedChannelsLastGroupNorm(torch.autograd.Function):
    """``act(GroupNorm(x) [+ residual])`` of a ``B x C x H x W`` bfloat16 channels-last CPU map.

    The output has ``x``'s dtype and layout; ``residual`` (optional) is a map like ``x``; ``relu`` applies a
    ReLU last. ``weight`` and ``bias`` (``C``, float32) get float32 gradients; the statistics are float32.
    """

    @staticmethod
    def forward(ctx,
                x: torch.Tensor,
                weight: torch.Tensor,
                bias: torch.Tensor,
                num_groups: int,
                eps: float,
                residual: Optional[torch.Tensor] = None,
                relu: bool = False) -> torch.Tensor:
        # Named for torch.profiler (benchmarks/train_step.py --profile counts it as normalisation).
        with torch.profiler.record_function('semibevseg::channels_last_group_norm'):
            y, mean, rstd = load_fused_group_norm().forward(x, weight, bias, num_groups, eps, residual, relu)
        # The ReLU's mask is read from its output: the next layer keeps that map anyway, so it costs no memory.
        ctx.save_for_backward(x, weight, mean, rstd, y if relu else None)
        ctx.num_groups = num_groups
        return y

    @staticmethod
    @once_differentiable
    def backward(ctx, grad_output: torch.Tensor) -> Tuple[Optional[torch.Tensor], ...]:
        x, weight, mean, rstd, relu_output = ctx.saved_tensors
        with torch.profiler.record_function('semibevseg::channels_last_group_norm_backward'):
            grad_input, grad_weight, grad_bias, grad_sum = load_fused_group_norm().backward(
                grad_output.contiguous(memory_format=torch.channels_last), x, mean, rstd, weight, ctx.num_groups,
                relu_output)
        grad_residual = grad_sum if ctx.needs_input_grad[5] else None
        return grad_input, grad_weight, grad_bias, None, None, grad_residual, None
