"""Evaluate a checkpoint; the BEV metric prints a per-class IoU table and the metrics go to --out.

Example:
    python tools/test.py CONFIG work_dirs/x/iter_2000.pth --out metrics.json
"""
import argparse
import json
import os
import os.path as osp
import sys

sys.path.insert(0, osp.abspath(osp.join(osp.dirname(__file__), '..')))  # noqa: E402

from mmengine.registry import RUNNERS
from mmengine.runner import Runner

from projects.SemiBEVSeg.semibevseg.engine import add_launch_arguments, load_tool_config


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description='Test (and evaluate) a BEV segmentation model')
    parser.add_argument('config', help='test config file path')
    parser.add_argument('checkpoint', help='checkpoint file')
    parser.add_argument('--out', help='write the metrics as JSON to this file')
    add_launch_arguments(parser, 'test_evaluator.threshold=0.4')
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    cfg = load_tool_config(args)
    if not osp.isfile(args.checkpoint):
        sys.exit(f'error: checkpoint not found: {args.checkpoint!r}')
    cfg.load_from = args.checkpoint
    runner = Runner.from_cfg(cfg) if 'runner_type' not in cfg else RUNNERS.build(cfg)
    metrics = runner.test()
    if args.out and runner.rank == 0:
        tmp_path = f'{args.out}.tmp'
        with open(tmp_path, 'w') as handle:
            json.dump({key: float(value) for key, value in metrics.items()}, handle, indent=2)
        os.replace(tmp_path, args.out)


if __name__ == '__main__':
    main()
