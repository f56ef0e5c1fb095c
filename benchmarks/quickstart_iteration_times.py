"""Seconds per iteration of CPU training configs end to end, float32 against their default precision.

Trains each config with ``tools/train.py`` (the real Runner, data loading included) for ``--iters``
iterations, once in float32 (``optim_wrapper.dtype=float32`` and channels-last off) and once as the config
stands (the CPU configs: bfloat16 autocast + channels-last), in ABBA order per config (float32, default,
default, float32) so that a linear drift of the machine's speed cancels. The figure of a run is the mean of
its logged 10-iteration windows after ``--skip`` iterations (the log's own ``time``); the figure of a precision
is the mean over its two runs. Prints one JSON document (and writes it with ``--out``).

Nothing else should run on the machine meanwhile (pause other training jobs: ``kill -STOP``).

Examples:
    python benchmarks/quickstart_iteration_times.py --out times.json
    python benchmarks/quickstart_iteration_times.py --configs configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py \\
        --data-root data/synthetic-3way/ --iters 40 --skip 20
"""
import argparse
import datetime
import glob
import json
import os
import os.path as osp
import platform
import subprocess
import sys
import tempfile
from typing import Dict, List

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..'))
QUICKSTART_CONFIGS = [
    'configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py',
    'configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
]
LOG_WINDOW = 10
ORDER = ('float32', 'default', 'default', 'float32')


def parse_args(argv: List[str] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--configs', nargs='+', default=QUICKSTART_CONFIGS, help='default: the quickstart\'s two')
    parser.add_argument('--iters', type=int, default=40, help='training iterations per run')
    parser.add_argument('--skip', type=int, default=20, help='first iterations left out of the figure (warm-up)')
    parser.add_argument(
        '--data-root',
        help='train on this world instead of the configs\' own (set on every training and validation dataset: '
        'the runner builds the validation set even when it never validates)')
    parser.add_argument('--out', help='also write the JSON here')
    args = parser.parse_args(argv)
    if args.skip < 0 or args.iters < args.skip + LOG_WINDOW or (args.iters - args.skip) % LOG_WINDOW:
        parser.error(f'--iters {args.iters} --skip {args.skip}: the timed part (iters - skip) must be a positive '
                     f'multiple of the log window ({LOG_WINDOW})')
    for config in args.configs:
        if not osp.isfile(osp.join(REPO_ROOT, config)):
            parser.error(f'--configs: no config file {config} (paths are relative to {REPO_ROOT})')
    if args.data_root and not osp.isdir(osp.join(REPO_ROOT, args.data_root)):
        parser.error(f'--data-root: no directory {args.data_root}')
    return args


def dataset_keys(dataset: dict, prefix: str) -> List[str]:
    """Config keys of the ``data_root`` of every leaf dataset under a (possibly wrapped) dataset config."""
    if 'datasets' in dataset:
        return [
            key for index, child in enumerate(dataset['datasets'])
            for key in dataset_keys(child, f'{prefix}.datasets.{index}')
        ]
    if 'dataset' in dataset:
        return dataset_keys(dataset['dataset'], f'{prefix}.dataset')
    return [f'{prefix}.data_root']


def run_options(config_path: str, precision: str, iters: int, data_root: str = None) -> List[str]:
    """``--cfg-options`` of one timed run: its length, no validation (not even at the end), the precision."""
    from mmengine.config import Config
    config = Config.fromfile(osp.join(REPO_ROOT, config_path))
    options = [
        f'train_cfg.max_iters={iters}', f'train_cfg.val_begin={iters + 1}',
        f'default_hooks.logger.interval={LOG_WINDOW}', f'log_processor.window_size={LOG_WINDOW}'
    ]
    if data_root:
        for loader in ('train_dataloader', 'val_dataloader'):
            options += [f'{key}={data_root}' for key in dataset_keys(config[loader].dataset, f'{loader}.dataset')]
    if precision == 'float32':
        model_key = 'model.segmentor' if 'segmentor' in config.model else 'model'
        options += ['optim_wrapper.dtype=float32', f'{model_key}.channels_last=False']
    return options


def window_times(scalars_path: str, skip: int) -> List[float]:
    """The logged training ``time`` (10-iteration means) of the windows after ``skip`` iterations.

    mmengine also logs at the end of each pass over the data loader, a shorter window: those rows are left out.
    """
    with open(scalars_path) as file:
        rows = [json.loads(line) for line in file if line.strip()]
    return [
        round(row['time'], 4) for row in rows
        if 'loss' in row and 'time' in row and row['iter'] > skip and row['iter'] % LOG_WINDOW == 0
    ]


def time_run(config_path: str, precision: str, args: argparse.Namespace) -> Dict:
    """Train one config at one precision in a fresh process and return its window times."""
    with tempfile.TemporaryDirectory(prefix='quickstart_times_') as work_dir:
        command = [
            sys.executable,
            osp.join(REPO_ROOT, 'tools', 'train.py'), config_path, '--work-dir', work_dir, '--cfg-options'
        ] + run_options(config_path, precision, args.iters, args.data_root)
        completed = subprocess.run(command, cwd=REPO_ROOT, capture_output=True, text=True)
        if completed.returncode != 0:
            raise RuntimeError(f'{config_path} ({precision}) failed:\n{completed.stderr[-3000:]}')
        scalars = glob.glob(osp.join(work_dir, '*', 'vis_data', 'scalars.json'))
        if len(scalars) != 1:
            raise RuntimeError(f'{config_path} ({precision}): expected one scalars.json in {work_dir}, found '
                               f'{len(scalars)}')
        times = window_times(scalars[0], args.skip)
        logs = glob.glob(osp.join(work_dir, '*', '*.log'))
        precision_line = ''
        if logs:
            with open(logs[0]) as file:
                precision_line = next((line.split(' - ')[-1].strip()
                                       for line in file if 'MixedPrecisionOptimWrapper: training in' in line), '')
    expected = (args.iters - args.skip) // LOG_WINDOW
    if len(times) != expected:
        raise RuntimeError(f'{config_path} ({precision}): {len(times)} logged windows after iteration {args.skip}, '
                           f'expected {expected}')
    return dict(precision=precision, window_times=times, log_precision=precision_line)


def summarise(runs: List[Dict]) -> Dict:
    """Mean window time per precision over its runs, and the speed-up of the default over float32."""
    means = {}
    for precision in ('float32', 'default'):
        times = [time for run in runs if run['precision'] == precision for time in run['window_times']]
        means[precision] = round(sum(times) / len(times), 4)
    return dict(
        seconds_per_iter_float32=means['float32'],
        seconds_per_iter_default=means['default'],
        speedup=round(means['float32'] / means['default'], 3))


def main() -> None:
    args = parse_args()
    import torch

    from projects.SemiBEVSeg.semibevseg.fileio import print_json_report
    report = dict(
        benchmark='quickstart_iteration_times',
        date=datetime.date.today().isoformat(),
        machine=f'{platform.processor() or platform.machine()}, {os.cpu_count()} cores',
        torch=torch.__version__,
        iters=args.iters,
        skip=args.skip,
        order=list(ORDER),
        data_root=args.data_root,
        configs={})
    for config_path in args.configs:
        runs = [time_run(config_path, precision, args) for precision in ORDER]
        report['configs'][config_path] = dict(runs=runs, **summarise(runs))
    print_json_report(report, args.out)


if __name__ == '__main__':
    main()
