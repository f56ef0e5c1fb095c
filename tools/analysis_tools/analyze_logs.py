"""Training curves from mmengine's ``scalars.json`` logs: losses and validation mIoU against iteration.

The reading, plotting and timing live in the package (``semibevseg.experiments.training_curves``); this
tool plots any set of work dirs side by side, or any logged keys (``--keys``), and summarises the training
time (``--summary``, as mmdet's ``cal_train_time``).

Examples:
    python tools/analysis_tools/analyze_logs.py work_dirs/sup-only work_dirs/semibevseg \
        --names sup-only semibevseg --out curves.png
    python tools/analysis_tools/analyze_logs.py work_dirs/semibevseg --keys loss_seg_consistency lr teacher/mIoU \
        --out keys.png
    python tools/analysis_tools/analyze_logs.py work_dirs/sup-only work_dirs/semibevseg --summary
"""
import argparse
import os.path as osp
import sys
from typing import Sequence

from projects.SemiBEVSeg.semibevseg.experiments.training_curves import (format_summary, load_scalars, plot_curves,
                                                                        plot_keys, train_time_summary)


def main(argv: Sequence[str] = None) -> None:
    parser = argparse.ArgumentParser(description='plot training curves of mmengine runs')
    parser.add_argument('work_dirs', nargs='+', help='work dirs (or scalars.json files)')
    parser.add_argument('--names', nargs='+', help='legend name per work dir (default: folder names)')
    parser.add_argument('--out', help='PNG to write')
    parser.add_argument(
        '--keys',
        nargs='+',
        help='plot these logged keys (e.g. loss lr teacher/mIoU) instead '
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
