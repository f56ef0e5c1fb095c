"""Which numeric precision a protocol run trains in, on this machine and as recorded by a run.

A config's ``optim_wrapper.dtype='auto'`` resolves per machine (bfloat16 where the CPU has AMX / AVX512-BF16,
float32 elsewhere), so two machines train the same config, with the same fingerprint, in two precisions. The
protocol records the resolved precision of every run and never continues or pairs runs across precisions.
"""
import glob
import json
import os.path as osp
import re
from typing import Optional, Tuple

from mmengine.config import Config

# The record each protocol run keeps in its work dir (its config fingerprint and precision).
RUN_RECORD = 'protocol_run.json'

# What MixedPrecisionOptimWrapper logs at the start of training ("training in bfloat16 autocast on the CPU ...").
_LOGGED_PRECISION = re.compile(r'MixedPrecisionOptimWrapper: training in (bfloat16|float16|float32)\b')


def training_precision(cfg: Config, device_type: Optional[str] = None) -> Tuple[str, str]:
    """The precision ``cfg`` trains in on this machine (bfloat16, float16 or float32) and why.

    Args:
        cfg: A run's resolved config.
        device_type: ``'cpu'`` or ``'cuda'``; ``None`` for mmengine's ``get_device()`` (what the Runner uses).

    Returns:
        ``('bfloat16' | 'float16' | 'float32', reason)``, the reason as the optim wrapper logs it.
    """
    from mmengine.device import get_device

    from ..engine.mixed_precision_optim_wrapper import resolve_precision
    wrapper = cfg.get('optim_wrapper') or {}
    wrapper_type = wrapper.get('type', 'OptimWrapper')
    wrapper_type = wrapper_type if isinstance(wrapper_type, str) else wrapper_type.__name__
    if wrapper_type == 'AmpOptimWrapper':
        dtype = wrapper.get('dtype') or 'float16'
        return str(dtype).replace('torch.', ''), f'{dtype} autocast (mmengine AmpOptimWrapper)'
    if wrapper_type != 'MixedPrecisionOptimWrapper':
        return 'float32', f'float32 ({wrapper_type} has no autocast)'
    dtype, reason = resolve_precision(
        wrapper.get('dtype', 'auto'),
        wrapper.get('device_type') or device_type or get_device())
    return ('float32' if dtype is None else str(dtype).replace('torch.', '')), reason


def recorded_precision(work_dir: str, record: Optional[dict] = None) -> Optional[str]:
    """The precision a run in ``work_dir`` trained in: its record's ``precision``, else its training log's.

    Runs recorded before the protocol kept the field have it only in the log line of
    ``MixedPrecisionOptimWrapper`` (``<work_dir>/<timestamp>/<timestamp>.log``, the first training log).

    Args:
        work_dir: The run's work dir.
        record: Its ``protocol_run.json`` or ``test_metrics.json`` content; ``None``: read ``protocol_run.json``.

    Returns:
        ``'bfloat16'``, ``'float16'``, ``'float32'`` or ``None`` when nothing says (no training log yet).
    """
    record_path = osp.join(work_dir, RUN_RECORD)
    if record is None and osp.isfile(record_path):
        with open(record_path) as stream:
            record = json.load(stream)
    if record and record.get('precision'):
        return record['precision']
    for log_path in sorted(glob.glob(osp.join(work_dir, '*', '*.log'))):
        with open(log_path, errors='replace') as stream:
            for line in stream:
                match = _LOGGED_PRECISION.search(line)
                if match:
                    return match.group(1)
    return None
