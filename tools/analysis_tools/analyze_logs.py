"""Training curves from mmengine's ``scalars.json`` logs: losses and validation mIoU against iteration.

The reading and plotting live in the package (``semibevseg.experiments.training_curves``); this tool plots
any set of work dirs side by side, or any logged keys (``--keys``), and summarises the training time
(``--summary``, as mmdet's ``cal_train_time``).

Examples:
    python tools/analysis_tools/analyze_logs.py work_dirs/sup-only work_dirs/semibevseg \
        --names sup-only semibevseg --out curves.png
    python tools/analysis_tools/analyze_logs.py work_dirs/semibevseg --keys loss_seg_consistency lr teacher/mIoU \
        --out keys.png
    python tools/analysis_tools/analyze_logs.py work_dirs/sup-only work_dirs/semibevseg --summary
"""
import argparse
import math
import os.path as osp
import sys
from typing import Dict, List, Sequence, Tuple

sys.path.insert(0, osp.abspath(osp.join(osp.dirname(__file__), '..', '..')))  # noqa: E402

from projects.SemiBEVSeg.semibevseg.experiments.training_curves import (  # noqa: E402,F401
    Records, load_scalars, miou_keys, plot_curves, scalar_files, supervised_loss, unlabeled_loss_keys,
    write_figure_atomic)


def logged_keys(runs: Dict[str, Tuple[Records, Records]]) -> List[str]:
    """Every numeric key any run logged (training and validation), ``iter`` / ``step`` excluded."""
    keys = set()
    for train, val in runs.values():
        for record in train + val:
            keys.update(key for key, value in record.items() if isinstance(value, (int, float)))
    return sorted(keys - {'iter', 'step'})


def plot_keys(runs: Dict[str, Tuple[Records, Records]], keys: Sequence[str], out: str, title: str = None) -> List[str]:
    """One subplot per key, one line per run, against iteration; the PNG is written atomically.

    Returns:
        The plotted series names (``run: key``).

    Raises:
        ValueError: a key no run logged (the message lists the keys that exist).
    """
    from matplotlib.figure import Figure
    available = logged_keys(runs)
    missing = [key for key in keys if key not in available]
    if missing:
        raise ValueError(f'no run logged {missing}; logged keys: {available}')
    columns = min(3, len(keys))
    rows = math.ceil(len(keys) / columns)
    figure = Figure(figsize=(5.2 * columns, 3.8 * rows), dpi=100)
    plotted = []
    for index, key in enumerate(keys):
        axes = figure.add_subplot(rows, columns, index + 1)
        for name, (train, val) in runs.items():
            is_val = any(key in r for r in val)
            points = [(r['iter'], r[key]) for r in (val if is_val else train)
                      if isinstance(r.get(key), (int, float)) and not math.isnan(r[key])]
            if points:
                axes.plot(*zip(*points), marker='o' if is_val else None, label=name)
                plotted.append(f'{name}: {key}')
        axes.set_title(key)
        axes.set_xlabel('iteration')
        axes.grid(alpha=0.3)
        if axes.get_lines():
            axes.legend(fontsize=8)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    write_figure_atomic(figure, out)
    return plotted


def train_time_summary(train: Records) -> Dict[str, float]:
    """Seconds per iteration from the ``time`` / ``data_time`` mmengine logs (each a window average).

    Returns:
        ``last_iter``, ``mean_s_per_iter`` (over the logged windows, the first one left out when there are
        several: it carries start-up), ``std_s_per_iter``, ``slowest_s_per_iter`` / ``fastest_s_per_iter``
        with their ``*_iter``, ``mean_data_s_per_iter`` and ``estimated_hours`` (mean x last iteration).

    Raises:
        ValueError: no training record carries ``time``.
    """
    timed = [r for r in train if isinstance(r.get('time'), (int, float))]
    if not timed:
        raise ValueError('no training record has a "time" entry (is the IterTimerHook in default_hooks?)')
    steady = timed[1:] if len(timed) > 1 else timed
    times = [r['time'] for r in steady]
    mean = sum(times) / len(times)
    slowest, fastest = max(steady, key=lambda r: r['time']), min(steady, key=lambda r: r['time'])
    data = [r['data_time'] for r in steady if isinstance(r.get('data_time'), (int, float))]
    last_iter = int(timed[-1]['iter'])
    return dict(last_iter=last_iter, mean_s_per_iter=mean,
                std_s_per_iter=math.sqrt(sum((t - mean) ** 2 for t in times) / len(times)),
                slowest_s_per_iter=slowest['time'], slowest_iter=int(slowest['iter']),
                fastest_s_per_iter=fastest['time'], fastest_iter=int(fastest['iter']),
                mean_data_s_per_iter=sum(data) / len(data) if data else float('nan'),
                estimated_hours=mean * last_iter / 3600.0)


def format_summary(name: str, summary: Dict[str, float]) -> str:
    return (f'{name}: {summary["last_iter"]} iterations, {summary["mean_s_per_iter"]:.3f} s/iter '
            f'(std {summary["std_s_per_iter"]:.3f}; data {summary["mean_data_s_per_iter"]:.3f}), slowest '
            f'{summary["slowest_s_per_iter"]:.3f} at iter {summary["slowest_iter"]}, fastest '
            f'{summary["fastest_s_per_iter"]:.3f} at iter {summary["fastest_iter"]}; about '
            f'{summary["estimated_hours"]:.2f} h of training')


def main(argv: Sequence[str] = None) -> None:
    parser = argparse.ArgumentParser(description='plot training curves of mmengine runs')
    parser.add_argument('work_dirs', nargs='+', help='work dirs (or scalars.json files)')
    parser.add_argument('--names', nargs='+', help='legend name per work dir (default: folder names)')
    parser.add_argument('--out', help='PNG to write')
    parser.add_argument('--keys', nargs='+', help='plot these logged keys (e.g. loss lr teacher/mIoU) instead '
                        'of the default supervised / unlabeled / mIoU panels')
    parser.add_argument('--summary', action='store_true', help='print the training time of each run')
    parser.add_argument('--title')
    args = parser.parse_args(argv)
    if args.out is None and not args.summary:
        parser.error('give --out PNG, --summary, or both')
    if args.keys and args.out is None:
        parser.error('--keys needs --out')
    names = args.names or [osp.basename(osp.normpath(path)) for path in args.work_dirs]
    if len(names) != len(args.work_dirs):
        parser.error(f'{len(names)} --names for {len(args.work_dirs)} work dirs')
    try:
        runs = {name: load_scalars(path) for name, path in zip(names, args.work_dirs)}
        if args.summary:
            for name, (train, _) in runs.items():
                print(format_summary(name, train_time_summary(train)))
        if args.out is not None:
            plotted = plot_keys(runs, args.keys, args.out, args.title) if args.keys else \
                plot_curves(runs, args.out, args.title)
            print(f'wrote {args.out}: ' + ', '.join(plotted))
    except (FileNotFoundError, ValueError) as error:
        sys.exit(f'analyze_logs.py: error: {error}')


if __name__ == '__main__':
    main()
