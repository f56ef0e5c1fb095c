"""Write a shortened copy of a training config: another data root, fewer iterations, BEV panels on.

The quickstart trains the CPU configs for a few hundred iterations instead of their full schedule; this
tool writes the resolved config it runs (into the report folder, so the run is reproducible from it):

- every ``data_root`` entry (datasets nested in ``ConcatDataset`` included) -> ``--data-root``;
- ``train_cfg.max_iters`` / ``val_interval``; each iteration-based scheduler's ``end`` and
  ``milestones`` scaled by the same factor;
- checkpoints every validation (and the last one), logging at most every ``val_interval / 2`` iterations,
  validation metrics logged at their iteration (``log_metric_by_epoch=False``);
- the EMA teacher's horizon scaled to the shorter run, so the teacher averages the same fraction of it:
  ``EMAWarmupMeanTeacherHook`` keeps its ramp ``min(1 - 1/(t + 1), max_decay)`` (it follows the iteration,
  so it needs no change) and its ceiling becomes ``max_decay ** (old_iters / max_iters)`` (0.99 over 2,000
  iterations -> 0.904 over 200: the last ~10 iterations, 5 % of the run as before; unscaled, the last ~100
  would be half of the short run);
  a constant-decay ``mmdet.MeanTeacherHook`` gets ``momentum`` ``1 - (1 - m) ** (old_iters / max_iters)``
  (the same decay scaled: at 0.001 a 150-iteration run would leave the teacher ~86 % at its initial weights);
- a ``BEVSegVisualizationHook`` (unless the config has one) drawing every ``--vis-interval`` val batches;
- optionally the dataloader worker count, and subsets of ``--val-samples`` validation and
  ``--test-samples`` test images spread evenly over the split (every validation image costs a forward pass
  per evaluated model at each validation; the final test can afford more).

Example:
    python tools/misc/quickstart_config.py configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py \
        work_dirs/quickstart/configs/sup-only.py --data-root data/synthetic-nuscenes --max-iters 300 \
        --val-interval 100 --cfg-options train_dataloader.dataset.ann_file=semibevseg_infos_train_labeled-0.1.json
"""
import argparse
import copy
import os
import os.path as osp
import sys
import tempfile

sys.path.insert(0, osp.abspath(osp.join(osp.dirname(__file__), '..', '..')))  # noqa: E402

from mmengine.config import Config, ConfigDict, DictAction  # noqa: E402

# The derivation steps are shared with the protocol runner (tools/experiments/compare.py).
from projects.SemiBEVSeg.semibevseg.experiments.config_derivation import (  # noqa: E402,F401
    evenly_spaced_subset, replace_data_roots, scale_ema_horizon, shorten_schedule)


def derive_config(base: str, data_root: str, max_iters: int, val_interval: int, vis_interval: int,
                  num_workers: int = None, val_samples: int = None, test_samples: int = None,
                  cfg_options: dict = None) -> Config:
    """The shortened config (see module docstring)."""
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
    cfg.setdefault('log_processor', ConfigDict(type='LogProcessor')).update(by_epoch=False,
                                                                            window_size=logger.interval)
    custom_hooks = list(cfg.get('custom_hooks') or [])
    if not any(hook.get('type') == 'BEVSegVisualizationHook' for hook in custom_hooks):
        custom_hooks.append(dict(type='BEVSegVisualizationHook', draw=True, interval=vis_interval))
    cfg.custom_hooks = custom_hooks
    return cfg


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description='shortened config for the quickstart')
    parser.add_argument('base', help='config to derive from')
    parser.add_argument('out', help='config file to write (.py)')
    parser.add_argument('--data-root', required=True)
    parser.add_argument('--max-iters', type=int, required=True)
    parser.add_argument('--val-interval', type=int, required=True)
    parser.add_argument('--vis-interval', type=int, default=10, help='draw every N-th validation batch')
    parser.add_argument('--num-workers', type=int, help='dataloader workers (default: the config\'s)')
    parser.add_argument('--val-samples', type=int, help='validate on this many images (default: all)')
    parser.add_argument('--test-samples', type=int, help='test on this many images (default: all)')
    parser.add_argument('--cfg-options', nargs='+', action=DictAction, help='further overrides, applied first')
    args = parser.parse_args(argv)
    if not osp.isfile(args.base):
        sys.exit(f'quickstart_config.py: error: config file not found: {args.base!r}')
    try:
        cfg = derive_config(args.base, args.data_root, args.max_iters, args.val_interval, args.vis_interval,
                            args.num_workers, args.val_samples, args.test_samples, args.cfg_options)
    except ValueError as error:
        sys.exit(f'quickstart_config.py: error: {error}')
    directory = osp.dirname(osp.abspath(args.out))
    os.makedirs(directory, exist_ok=True)
    handle, tmp_path = tempfile.mkstemp(dir=directory, suffix='.py')
    os.close(handle)
    try:
        cfg.dump(tmp_path)
        os.replace(tmp_path, args.out)
    finally:
        if osp.exists(tmp_path):
            os.remove(tmp_path)
    print(f'wrote {args.out}: {args.max_iters} iterations, validation every {args.val_interval}, '
          f'data from {args.data_root}')


if __name__ == '__main__':
    main()
