"""Launcher and work-dir set-up shared by tools/train.py and tools/test.py."""
import argparse
import gc
import os
import os.path as osp
import sys
from contextlib import contextmanager
from typing import Iterator, Optional

import torch
import torch.distributed as torch_dist
from mmengine.config import Config, DictAction

from .config_loading import load_config


def add_launch_arguments(parser: argparse.ArgumentParser, cfg_options_example: str) -> None:
    """The arguments tools/train.py and tools/test.py share: work dir, config overrides, launcher."""
    parser.add_argument('--work-dir', help='directory for logs and checkpoints')
    parser.add_argument(
        '--cfg-options', nargs='+', action=DictAction, help=f'override config entries, e.g. {cfg_options_example}')
    parser.add_argument('--launcher', choices=['none', 'pytorch', 'slurm', 'mpi'], default='none')
    parser.add_argument('--local_rank', '--local-rank', type=int, default=0)


def load_tool_config(args: argparse.Namespace) -> Config:
    """Load ``args.config`` with ``args.cfg_options`` and set up the launch; exit with a named error."""
    os.environ.setdefault('LOCAL_RANK', str(args.local_rank))
    try:
        cfg = load_config(args.config, args.cfg_options)
    except (FileNotFoundError, KeyError, ValueError) as error:
        sys.exit(f'error: {error.args[0]}')
    configure_launch(cfg, args.config, args.launcher, args.work_dir)
    return cfg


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
            cfg.model_wrapper_cfg = dict(
                type='MMDistributedDataParallel',
                broadcast_buffers=False,
                find_unused_parameters=cfg.get('find_unused_parameters', False),
                device_ids=None)


@contextmanager
def distributed_process_group_closed_at_exit() -> Iterator[None]:
    """Destroy the process group, if one was started, when the tool's work ends (also on error or exit).

    A gloo group left to the interpreter's finalisation still owns worker threads; destroying them then
    aborts the process ("terminate called without an active exception", SIGABRT) after the work has
    finished, which failed ``tools/dist_test.sh`` and ``tools/dist_train.sh`` at random. torch asks every
    process to call ``destroy_process_group`` before it exits. The Runner sits in reference cycles, so its
    DDP wrapper, whose reducer holds the group, outlives the tool's ``main``: unless the cycles are collected
    first, destroying the group only unregisters it and the group itself still dies in finalisation.
    """
    try:
        yield
    finally:
        if torch_dist.is_available() and torch_dist.is_initialized():
            gc.collect()
            torch_dist.destroy_process_group()
