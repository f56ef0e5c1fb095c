"""Derive a config from another: another data root, a shorter schedule, a subset of a split.

Shared by the quickstart (``tools/misc/quickstart_config.py``) and the protocol runner
(``tools/experiments/compare.py``): both train the project's configs on another world or for fewer
iterations, and the derived config must keep every ratio of the original schedule (lr step, EMA horizon).
"""
import json
import os.path as osp
from typing import Any

from mmengine.config import Config


def replace_data_roots(node: Any, data_root: str) -> int:
    """Set every ``data_root`` key below ``node`` to ``data_root``; returns how many were set."""
    count = 0
    if isinstance(node, dict):
        for key, value in node.items():
            if key == 'data_root':
                node[key] = data_root
                count += 1
            else:
                count += replace_data_roots(value, data_root)
    elif isinstance(node, (list, tuple)):
        for value in node:
            count += replace_data_roots(value, data_root)
    return count


def scale_ema_horizon(hook: dict, factor: float) -> None:
    """Raise an EMA teacher hook's decay to the power ``factor = old_iters / new_iters`` (other hooks: as is).

    The EMA horizon ``1 / (1 - decay)`` then shrinks by about ``factor``, i.e. covers the same fraction of
    the shorter run. ``EMAWarmupMeanTeacherHook``: its ceiling ``max_decay``, the ramp itself unchanged;
    ``mmdet.MeanTeacherHook``: its constant decay ``1 - momentum``.
    """
    if hook.get('type') == 'EMAWarmupMeanTeacherHook':
        hook['max_decay'] = hook.get('max_decay', 0.999) ** factor
    elif hook.get('type') in ('mmdet.MeanTeacherHook', 'MeanTeacherHook'):
        hook['momentum'] = 1 - (1 - hook.get('momentum', 0.001)) ** factor


def shorten_schedule(cfg: Config, max_iters: int, val_interval: int) -> None:
    """New ``max_iters`` / ``val_interval``; LR milestones and ends and the EMA horizon scale with them.

    Raises:
        ValueError: the config's loop is not iteration-based, or a scheduler counts epochs.
    """
    train_cfg = cfg.get('train_cfg')
    if not train_cfg or 'max_iters' not in train_cfg:
        raise ValueError(f'shortening a schedule needs an iteration-based train_cfg (max_iters); this config has '
                         f'{train_cfg}')
    old_iters = train_cfg['max_iters']
    train_cfg.max_iters, train_cfg.val_interval = max_iters, val_interval
    for hook in cfg.get('custom_hooks') or []:
        scale_ema_horizon(hook, old_iters / max_iters)
    schedulers = cfg.get('param_scheduler') or []
    for scheduler in schedulers if isinstance(schedulers, list) else [schedulers]:
        if scheduler.get('by_epoch', True):
            raise ValueError(f'scheduler {scheduler} counts epochs; expected by_epoch=False')
        for key in ('begin', 'end'):
            if key in scheduler:
                scheduler[key] = min(max_iters, int(round(scheduler[key] * max_iters / old_iters)))
        if 'milestones' in scheduler:
            scheduler.milestones = [max(1, int(round(m * max_iters / old_iters))) for m in scheduler.milestones]


def evenly_spaced_subset(dataset_cfg: dict, num_samples: int) -> None:
    """Restrict a dataset config to ``num_samples`` indices spread over its info file (mmengine ``indices``).

    Raises:
        ValueError: the dataset has no ``ann_file``, the info file is missing or empty (named in the message).
    """
    if 'ann_file' not in dataset_cfg:
        raise ValueError(f'a subset needs a dataset with an ann_file, got {dataset_cfg.get("type")}')
    ann_file = dataset_cfg['ann_file']
    path = ann_file if osp.isabs(ann_file) else osp.join(dataset_cfg.get('data_root', ''), ann_file)
    if not osp.isfile(path):
        raise ValueError(f'info file not found: {path!r} (needed to pick the subset)')
    with open(path) as handle:
        total = len(json.load(handle)['data_list'])
    if total == 0:
        raise ValueError(f'info file {path!r} has no samples')
    count = min(num_samples, total)
    dataset_cfg['indices'] = sorted({int(round(i * (total - 1) / max(count - 1, 1))) for i in range(count)})
