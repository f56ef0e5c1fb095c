"""Derive a config from another: another data root, a shorter schedule, a subset of a split.

Shared by the quickstart (``tools/quickstart.py``), the protocol runner (``tools/experiments/compare.py``)
and the tests that train: all train the project's configs on another world or for fewer iterations, and
the derived config must keep every ratio of the original schedule (lr step, EMA horizon).
"""
import copy
import json
import os.path as osp
from typing import Any, Optional, Tuple

from mmengine.config import Config, ConfigDict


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


def set_input_size(node: Any, scale: Tuple[int, int]) -> int:
    """Set the ``scale`` of every ``Resize3D`` step below ``node``; returns how many were set.

    Args:
        node: A dataloader, dataset or pipeline of a config (a ``Config`` itself is no ``dict``: pass its
            entries).
        scale: The network input, ``(width, height)``.
    """
    count = 0
    if isinstance(node, dict):
        if node.get('type') == 'Resize3D':
            node['scale'] = tuple(scale)
            return 1
        for value in node.values():
            count += set_input_size(value, scale)
    elif isinstance(node, (list, tuple)):
        for value in node:
            count += set_input_size(value, scale)
    return count


# Hooks whose EMA decay is ``1 - momentum``, with their libraries' default momentum.
_DEFAULT_MOMENTUM = {'mmdet.MeanTeacherHook': 0.001, 'MeanTeacherHook': 0.001, 'EMAHook': 0.0002}


def scale_ema_horizon(hook: dict, factor: float) -> None:
    """Raise an EMA teacher hook's decay to the power ``factor = old_iters / new_iters`` (other hooks: as is).

    The EMA horizon ``1 / (1 - decay)`` then shrinks by about ``factor``, i.e. covers the same fraction of
    the shorter run. ``EMAWarmupMeanTeacherHook``: its ceiling ``max_decay``, the ramp itself unchanged;
    ``mmdet.MeanTeacherHook``: its constant decay ``1 - momentum``; mmengine's ``EMAHook`` (weight averages
    of one network): its decay ``1 - momentum``, for ``MomentumAnnealingEMA`` the floor of its ramp (the
    ramp itself unchanged).
    """
    if hook.get('type') == 'EMAWarmupMeanTeacherHook':
        hook['max_decay'] = hook.get('max_decay', 0.999)**factor
    elif hook.get('type') in _DEFAULT_MOMENTUM:
        hook['momentum'] = 1 - (1 - hook.get('momentum', _DEFAULT_MOMENTUM[hook['type']]))**factor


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


def derive_short_run_config(base: str,
                            data_root: str,
                            max_iters: int,
                            val_interval: int,
                            vis_interval: int = 10,
                            num_workers: Optional[int] = None,
                            val_samples: Optional[int] = None,
                            test_samples: Optional[int] = None,
                            cfg_options: Optional[dict] = None) -> Config:
    """A config file's short run on another world, as the quickstart trains it.

    - ``cfg_options`` merged first (dotted keys, as ``--cfg-options``);
    - every ``data_root`` of the three dataloaders (``ConcatDataset`` children included) -> ``data_root``;
    - the schedule shortened (:func:`shorten_schedule`: LR milestones, ends and the EMA horizon scale);
    - a checkpoint every validation and the last one, logging at most every ``val_interval / 2``
      iterations, validation metrics logged at their iteration;
    - a ``BEVSegVisualizationHook`` (unless the config has one) drawing every ``vis_interval`` val batches;
    - optionally the dataloader worker count, and subsets of ``val_samples`` validation and
      ``test_samples`` test images spread evenly over the split (:func:`evenly_spaced_subset`; every
      validation image costs a forward pass per evaluated model at each validation).

    Args:
        base: Config file to derive from.
        data_root: Dataset root of every dataloader (a trailing ``/`` is added).
        max_iters: Training iterations, at least 1.
        val_interval: Validation (and checkpoint) every this many iterations, in ``[1, max_iters]``.
        vis_interval: The added visualization hook draws every this many validation batches.
        num_workers: Workers of every dataloader; ``None`` keeps the config's.
        val_samples: Validation images during training; ``None`` or 0: the whole split.
        test_samples: Images of the final evaluation; ``None`` or 0: the whole split.
        cfg_options: Overrides applied before the derivation.

    Returns:
        The derived config.

    Raises:
        ValueError: a bad schedule, a dataloader without ``data_root``, or a subset's missing info file.
    """
    if max_iters < 1 or not 1 <= val_interval <= max_iters:
        raise ValueError(f'need max_iters >= 1 and 1 <= val_interval <= max_iters, got {max_iters}, {val_interval}')
    cfg = Config.fromfile(base)
    if cfg_options:
        cfg.merge_from_dict(cfg_options)
    data_root = data_root.rstrip('/') + '/'
    for key in ('train_dataloader', 'val_dataloader', 'test_dataloader'):
        if key in cfg and replace_data_roots(cfg[key], data_root) == 0:
            raise ValueError(f'{base}: {key} has no data_root to point at {data_root}')
        if num_workers is not None and key in cfg:
            cfg[key].num_workers = num_workers
            cfg[key].persistent_workers = num_workers > 0
    # The two loaders may be one object in the parsed config (``test_dataloader = val_dataloader``).
    cfg.test_dataloader = copy.deepcopy(cfg.test_dataloader)
    for key, num_samples in (('val_dataloader', val_samples), ('test_dataloader', test_samples)):
        if num_samples:
            evenly_spaced_subset(cfg[key].dataset, num_samples)
    shorten_schedule(cfg, max_iters, val_interval)
    hooks = cfg.setdefault('default_hooks', ConfigDict())
    hooks.setdefault('checkpoint', ConfigDict(type='CheckpointHook')).update(
        by_epoch=False, interval=val_interval, save_last=True, max_keep_ckpts=1)
    logger = hooks.setdefault('logger', ConfigDict(type='LoggerHook'))
    logger.update(interval=max(1, min(logger.get('interval', 50), val_interval // 2)), log_metric_by_epoch=False)
    cfg.setdefault('log_processor', ConfigDict(type='LogProcessor')).update(by_epoch=False, window_size=logger.interval)
    custom_hooks = list(cfg.get('custom_hooks') or [])
    if not any(hook.get('type') == 'BEVSegVisualizationHook' for hook in custom_hooks):
        custom_hooks.append(dict(type='BEVSegVisualizationHook', draw=True, interval=vis_interval))
    cfg.custom_hooks = custom_hooks
    return cfg
