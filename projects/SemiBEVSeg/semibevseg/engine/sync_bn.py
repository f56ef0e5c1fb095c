"""``tools/train.py --sync-bn``: synchronise the BatchNorm statistics (PON's stem BN) across DDP processes.

mmengine converts the model's BatchNorm layers when ``cfg.sync_bn`` is set and training is distributed
(``'torch'``: ``torch.nn.SyncBatchNorm``, ``'mmcv'``: mmcv's). With 4 images per GPU the stem BN's batch
statistics are noisy; synchronised, they are those of the global batch. torch's SyncBatchNorm runs on GPUs
only, so a CPU (gloo) run is refused rather than failing at the first step.
"""
import sys
from typing import Optional

from mmengine.config import Config

SYNC_BN_CHOICES = ('none', 'torch', 'mmcv')


def apply_sync_bn(cfg: Config, implementation: str, launcher: str, cuda_available: bool) -> Optional[str]:
    """Set ``cfg.sync_bn`` for a distributed GPU run; returns what was set (None when nothing was).

    Args:
        cfg: The training config, modified in place.
        implementation: ``none``, ``torch`` or ``mmcv``.
        launcher: ``none``, ``pytorch``, ``slurm`` or ``mpi``.
        cuda_available: ``torch.cuda.is_available()``.

    Raises:
        ValueError: an unknown implementation, or a distributed run without CUDA.
    """
    if implementation not in SYNC_BN_CHOICES:
        raise ValueError(f'--sync-bn must be one of {SYNC_BN_CHOICES}, got {implementation!r}')
    if implementation == 'none':
        return None
    if launcher == 'none':
        print(
            '--sync-bn: a single process has nothing to synchronise; ignored (use tools/dist_train.sh or '
            'tools/slurm_train.sh)',
            file=sys.stderr)
        return None
    if not cuda_available:
        raise ValueError('--sync-bn: SyncBatchNorm needs CUDA; a CPU (gloo) run keeps per-process BatchNorm '
                         'statistics, drop --sync-bn there')
    cfg.sync_bn = implementation
    return implementation
