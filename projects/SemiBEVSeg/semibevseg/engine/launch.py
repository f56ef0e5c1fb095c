"""Launcher and work-dir set-up shared by tools/train.py and tools/test.py."""
import os.path as osp
from typing import Optional

import torch
import torch.distributed as torch_dist
from mmengine.config import Config


def configure_launch(cfg: Config, config_path: str, launcher: str, work_dir: Optional[str]) -> None:
    """Set ``cfg.launcher`` and ``cfg.work_dir``; start a gloo process group on CPU-only machines.

    mmengine's PyTorch launcher calls ``torch.cuda.set_device`` unconditionally, which a CPU build of torch
    lacks; starting the gloo group here first makes the Runner reuse it, and a CPU model wrapper replaces
    the GPU one, so ``tools/dist_train.sh CONFIG 2`` runs on a laptop or a CPU CI machine as on GPUs.

    Args:
        cfg: Loaded config, modified in place.
        config_path: Path of the config, for the default work dir ``work_dirs/<config name>``.
        launcher: ``none``, ``pytorch``, ``slurm`` or ``mpi``.
        work_dir: Explicit work dir, or None for the config's or the default one.
    """
    cfg.launcher = launcher
    if work_dir is not None:
        cfg.work_dir = work_dir
    elif cfg.get('work_dir') is None:
        cfg.work_dir = osp.join('./work_dirs', osp.splitext(osp.basename(config_path))[0])
    if launcher == 'pytorch' and not torch.cuda.is_available():
        cfg.env_cfg.setdefault('dist_cfg', {})['backend'] = 'gloo'
        if not torch_dist.is_initialized():
            torch_dist.init_process_group(backend='gloo')
        if cfg.get('model_wrapper_cfg') is None:
            # mmengine's default wrapper passes device_ids=[LOCAL_RANK], which DDP refuses for CPU modules.
            cfg.model_wrapper_cfg = dict(type='MMDistributedDataParallel', broadcast_buffers=False,
                                         find_unused_parameters=cfg.get('find_unused_parameters', False),
                                         device_ids=None)
