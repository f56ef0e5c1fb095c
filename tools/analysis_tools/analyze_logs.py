"""Training curves from mmengine's ``scalars.json`` logs: losses and validation mIoU against iteration.

The reading and plotting live in the package (``semibevseg.experiments.training_curves``); this tool plots
any set of work dirs side by side.

Example:
    python tools/analysis_tools/analyze_logs.py work_dirs/sup-only work_dirs/semibevseg \
        --names sup-only semibevseg --out curves.png
"""
import argparse
import os.path as osp
import sys
from typing import Sequence

sys.path.insert(0, osp.abspath(osp.join(osp.dirname(__file__), '..', '..')))  # noqa: E402

from projects.SemiBEVSeg.semibevseg.experiments.training_curves import (  # noqa: E402,F401
    Records, load_scalars, miou_keys, plot_curves, scalar_files, supervised_loss, unlabeled_loss_keys)


def main(argv: Sequence[str] = None) -> None:
    parser = argparse.ArgumentParser(description='plot training curves of mmengine runs')
    parser.add_argument('work_dirs', nargs='+', help='work dirs (or scalars.json files)')
    parser.add_argument('--names', nargs='+', help='legend name per work dir (default: folder names)')
    parser.add_argument('--out', required=True, help='PNG to write')
    parser.add_argument('--title')
    args = parser.parse_args(argv)
    names = args.names or [osp.basename(osp.normpath(path)) for path in args.work_dirs]
    if len(names) != len(args.work_dirs):
        parser.error(f'{len(names)} --names for {len(args.work_dirs)} work dirs')
    try:
        runs = {name: load_scalars(path) for name, path in zip(names, args.work_dirs)}
    except (FileNotFoundError, ValueError) as error:
        sys.exit(f'analyze_logs.py: error: {error}')
    plotted = plot_curves(runs, args.out, args.title)
    print(f'wrote {args.out}: ' + ', '.join(plotted))


if __name__ == '__main__':
    main()
