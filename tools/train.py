"""Train a SemiBEVSeg model with the mmengine Runner.

Examples:
    python tools/train.py configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py
    tools/dist_train.sh CONFIG 8 --cfg-options train_dataloader.batch_size=4 --amp
"""
import argparse
import os.path as osp
import sys

import torch
from mmengine.registry import RUNNERS
from mmengine.runner import Runner

from projects.SemiBEVSeg.semibevseg.engine import (PREEMPTED_EXIT_STATUS, NoReadableCheckpointError, TrainingPreempted,
                                                   add_launch_arguments, bev_datasets, describe_dead_workers,
                                                   distributed_process_group_closed_at_exit, find_resumable_checkpoint,
                                                   load_tool_config)
from projects.SemiBEVSeg.semibevseg.engine.sync_bn import SYNC_BN_CHOICES, apply_sync_bn


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description='Train a BEV segmentation model')
    parser.add_argument('config', help='train config file path')
    parser.add_argument(
        '--amp',
        action='store_true',
        help='automatic mixed precision: bfloat16 autocast on a CPU with AMX / AVX512-BF16 and on '
        'CUDA (MixedPrecisionOptimWrapper); float32 with a log line where neither is possible')
    parser.add_argument(
        '--amp-dtype',
        choices=['auto', 'bfloat16', 'float16'],
        default='auto',
        help='with --amp: auto (bfloat16 where supported, else float16 on CUDA), bfloat16, or '
        'float16 (CUDA only, dynamic loss scaling)')
    parser.add_argument(
        '--auto-scale-lr', action='store_true', help='scale the learning rate by the actual global batch size')
    parser.add_argument(
        '--resume',
        nargs='?',
        type=str,
        const='auto',
        help='resume from the given checkpoint, or from the newest readable one in work-dir '
        'when no path is given (a truncated or corrupt one is named and stepped over)')
    parser.add_argument(
        '--sync-bn',
        choices=SYNC_BN_CHOICES,
        default='none',
        help='synchronise BatchNorm statistics (the stem BN) across GPUs under DDP')
    add_launch_arguments(parser, 'train_dataloader.batch_size=4')
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    cfg = load_tool_config(args)
    if args.amp:
        cfg.optim_wrapper.type = 'MixedPrecisionOptimWrapper'
        cfg.optim_wrapper.dtype = args.amp_dtype
        cfg.optim_wrapper.setdefault('loss_scale', 'dynamic')
    if args.auto_scale_lr:
        if 'auto_scale_lr' not in cfg:
            sys.exit(f'error: --auto-scale-lr needs an auto_scale_lr entry (base_batch_size) in {args.config}')
        cfg.auto_scale_lr.enable = True
    try:
        apply_sync_bn(cfg, args.sync_bn, args.launcher, torch.cuda.is_available())
    except ValueError as error:
        sys.exit(f'error: {error}')
    if args.resume == 'auto':
        cfg.resume = True
        try:
            cfg.load_from = find_resumable_checkpoint(cfg.work_dir)
        except NoReadableCheckpointError as error:
            sys.exit(f'error: {error}')
        if cfg.load_from is None:  # no checkpoint in work-dir yet: start from scratch, as mmengine does
            print(f'--resume: no checkpoint in {cfg.work_dir}; training starts from scratch', file=sys.stderr)
            cfg.resume = False
    elif args.resume is not None:
        if not osp.isfile(args.resume):
            sys.exit(f'error: checkpoint to resume from not found: {args.resume!r}')
        cfg.resume = True
        cfg.load_from = args.resume
    runner = Runner.from_cfg(cfg) if 'runner_type' not in cfg else RUNNERS.build(cfg)
    try:
        runner.train()
    except TrainingPreempted as preempted:
        # SIGTERM (PreemptionHook): the checkpoint is saved; a distinct status so tools/slurm_train.sh requeues.
        print(f'{preempted}', file=sys.stderr)
        sys.exit(PREEMPTED_EXIT_STATUS)
    except RuntimeError as error:
        # A data-loader worker killed while the model step runs (torch raises from its SIGCHLD handler, outside
        # the data iterator DataLoaderFaultHook wraps): name the worker and its last sample all the same.
        message = describe_dead_workers(error, bev_datasets(runner.train_dataloader.dataset))
        if message is None:
            raise
        sys.exit(f'error: {message}')


if __name__ == '__main__':
    with distributed_process_group_closed_at_exit():
        main()
