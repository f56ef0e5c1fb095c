"""Training samples per second of one data-loading worker, with conjoint rotation off and on.

Builds a training dataset of a semi-supervised config (labeled subset by default) on real data and times
``dataset[i]`` in this process, single-threaded like a DataLoader worker (OpenCV and torch on one
thread), for each rotation mode:

- ``off``: ConjointRotation with p = 0 (it returns the sample untouched);
- ``config``: the config's own ConjointRotation (p = 0.5);
- ``on``: every sample rotated (p = 1) in the config's order: before the resize, at the original resolution
  (the paper's order);
- ``after-resize-every``: every sample rotated after the resize, at the network input size.

Prints one JSON document (and writes it with ``--out``).

Examples:
    python benchmarks/data_pipeline.py --data-root data/synthetic-nuscenes/
    python benchmarks/data_pipeline.py --subset unlabeled --samples 60 --modes off on
"""
import argparse
import copy
import platform
import time
from typing import List, Tuple

import cv2
import numpy as np
import torch

from projects.SemiBEVSeg.semibevseg.fileio import print_json_report

DEFAULT_CONFIG = 'configs/semibevseg/semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py'
MODES = ('off', 'config', 'on', 'after-resize-every')


def parse_args(argv: List[str] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--config', default=DEFAULT_CONFIG, help='semi-supervised config (its train datasets)')
    parser.add_argument('--data-root', default='data/synthetic-nuscenes/', help='dataroot with the info files')
    parser.add_argument('--subset', default='labeled', choices=['labeled', 'unlabeled'])
    parser.add_argument('--samples', type=int, default=40, help='timed samples per mode')
    parser.add_argument('--warmup', type=int, default=3, help='untimed samples first (file cache, allocators)')
    parser.add_argument('--modes', nargs='+', default=list(MODES), choices=MODES)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--out', help='also write the JSON here')
    return parser.parse_args(argv)


def rotation_index(pipeline: list, config: str) -> int:
    indices = [i for i, step in enumerate(pipeline) if step['type'] == 'ConjointRotation']
    if len(indices) != 1:
        raise ValueError(f'{config}: expected one ConjointRotation in the training pipeline, found {len(indices)}')
    return indices[0]


def pipeline_for_mode(pipeline: list, mode: str, config: str) -> list:
    """The training pipeline with its ConjointRotation set up for ``mode``."""
    pipeline = copy.deepcopy(pipeline)
    index = rotation_index(pipeline, config)
    rotation = pipeline[index]
    if mode == 'off':
        rotation['prob'] = 0.0
    elif mode == 'on':
        rotation['prob'] = 1.0
    elif mode == 'after-resize-every':
        resize = [i for i, step in enumerate(pipeline) if step['type'] == 'Resize3D']
        if not resize or resize[0] < index:
            raise ValueError(f'{config}: expected ConjointRotation before Resize3D')
        rotation['prob'] = 1.0
        pipeline.insert(resize[0], pipeline.pop(index))
    return pipeline


def time_samples(dataset, samples: int, warmup: int) -> Tuple[float, float]:
    """Samples per wall-clock second and per CPU second of ``dataset[i]`` over ``samples`` indices.

    The CPU-second figure counts this process's own CPU time, so it stays comparable on a shared machine.
    """
    for index in range(warmup):
        dataset[index % len(dataset)]
    start, cpu_start = time.perf_counter(), time.process_time()
    for index in range(warmup, warmup + samples):
        dataset[index % len(dataset)]
    return samples / (time.perf_counter() - start), samples / (time.process_time() - cpu_start)


def main() -> None:
    args = parse_args()
    from mmdet3d.registry import DATASETS
    from mmengine.registry import DefaultScope

    import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
    from projects.SemiBEVSeg.semibevseg.engine import load_config

    # A DataLoader worker runs single-threaded (mmengine sets opencv_num_threads=0 in workers).
    cv2.setNumThreads(0)
    torch.set_num_threads(1)
    cfg = load_config(args.config)
    DefaultScope.get_instance('data_pipeline_benchmark', scope_name=cfg.get('default_scope', 'mmdet3d'))
    datasets = cfg.train_dataloader.dataset.get('datasets')
    if not datasets or len(datasets) != 2:
        raise ValueError(f'{args.config}: expected a ConcatDataset of [labeled, unlabeled] training datasets')
    dataset_cfg = copy.deepcopy(datasets[0 if args.subset == 'labeled' else 1])
    dataset_cfg['data_root'] = args.data_root
    results, cpu_results = {}, {}
    for mode in args.modes:
        np.random.seed(args.seed)
        mode_cfg = dict(dataset_cfg, pipeline=pipeline_for_mode(dataset_cfg['pipeline'], mode, args.config))
        dataset = DATASETS.build(mode_cfg)
        results[mode], cpu_results[mode] = time_samples(dataset, args.samples, args.warmup)
    report = dict(
        benchmark='data_pipeline',
        config=args.config,
        data_root=args.data_root,
        subset=args.subset,
        samples=args.samples,
        input_size=list(cfg.get('input_size', ())),
        cpu=platform.processor() or platform.machine(),
        samples_per_s_per_worker=results,
        samples_per_cpu_s_per_worker=cpu_results)
    for name, figures in (('', results), ('cpu_', cpu_results)):
        if 'off' in figures and 'on' in figures:
            report[f'{name}on_over_off'] = figures['on'] / figures['off']
        if 'on' in figures and 'after-resize-every' in figures:
            report[f'{name}after_resize_every_over_on'] = figures['after-resize-every'] / figures['on']
    print_json_report(report, args.out)


if __name__ == '__main__':
    main()
