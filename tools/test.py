"""Evaluate a checkpoint: per-class IoU table in the log; optionally metrics JSON, predictions, panels.

Examples:
    python tools/test.py CONFIG work_dirs/x/iter_2000.pth --out-metrics metrics.json
    python tools/test.py CONFIG CHECKPOINT --out predictions.pkl           # every prediction, as in mmdet
    python tools/test.py CONFIG CHECKPOINT --show-dir work_dirs/x/panels  # one panel per test image
    python tools/test.py CONFIG CHECKPOINT --show --wait-time 2           # look at them in a window

``--out`` pickles the predictions (``DumpBEVSegPredictions``; read back with
``semibevseg.evaluation.load_bev_predictions``). ``--show-dir`` writes, for every test image, the panel of
camera image, ground truth and prediction (invalid cells black) and per-class probabilities, named after
the sample-data token; the folder is checked for writing before the model runs.
"""
import argparse
import copy
import os
import os.path as osp
import sys

from mmengine.config import Config, ConfigDict
from mmengine.registry import RUNNERS
from mmengine.runner import Runner

from projects.SemiBEVSeg.semibevseg.engine import (add_launch_arguments, distributed_process_group_closed_at_exit,
                                                   load_tool_config)
from projects.SemiBEVSeg.semibevseg.evaluation.metrics.dump_bev_seg_predictions import PICKLE_SUFFIXES
from projects.SemiBEVSeg.semibevseg.fileio import write_json_atomic
from projects.SemiBEVSeg.semibevseg.visualization import ensure_writable_dir

VISUALIZATION_HOOK = 'BEVSegVisualizationHook'


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description='Test (and evaluate) a BEV segmentation model')
    parser.add_argument('config', help='test config file path')
    parser.add_argument('checkpoint', help='checkpoint file')
    parser.add_argument('--out', help='dump the predictions of every test sample to this .pkl file (as mmdet)')
    parser.add_argument('--out-probs', action='store_true', help='with --out: also store the probabilities')
    parser.add_argument('--out-metrics', help='write the metrics as JSON to this file')
    parser.add_argument('--show-dir', help='write one panel per test image into this folder')
    parser.add_argument('--show', action='store_true', help='show each panel in a window (needs a display)')
    parser.add_argument('--wait-time', type=float, default=2.0, help='seconds each shown panel stays up')
    add_launch_arguments(parser, 'test_evaluator.threshold=0.4')
    return parser.parse_args(argv)


def check_outputs(args: argparse.Namespace) -> None:
    """Refuse unusable output arguments before anything is built or written."""
    if args.out is not None and not args.out.endswith(PICKLE_SUFFIXES):
        hint = '; the metrics JSON is --out-metrics' if args.out.endswith('.json') else ''
        sys.exit(f'error: --out {args.out!r} dumps predictions and must end with .pkl or .pickle{hint}')
    if args.out_probs and args.out is None:
        sys.exit('error: --out-probs needs --out')
    for flag, path in (('--out', args.out), ('--out-metrics', args.out_metrics)):
        if path is not None:
            try:
                ensure_writable_dir(osp.dirname(osp.abspath(path)), f'the folder of {flag}')
            except OSError as error:
                sys.exit(f'error: {error}')
    if args.show_dir is not None:
        try:
            ensure_writable_dir(args.show_dir, '--show-dir')
        except OSError as error:
            sys.exit(f'error: {error}')
    if args.show and sys.platform.startswith('linux') and not (os.environ.get('DISPLAY')
                                                               or os.environ.get('WAYLAND_DISPLAY')):
        sys.exit('error: --show needs a display (DISPLAY is not set); use --show-dir DIR to write the panels')


def trigger_visualization_hook(cfg: Config, args: argparse.Namespace) -> None:
    """Switch the ``default_hooks.visualization`` entry on for ``--show`` / ``--show-dir`` (added if absent)."""
    if not (args.show or args.show_dir):
        return
    hooks = cfg.setdefault('default_hooks', ConfigDict())
    hook = hooks.get('visualization')
    if hook is None:
        hook = hooks['visualization'] = ConfigDict(type=VISUALIZATION_HOOK)
    elif hook.get('type') != VISUALIZATION_HOOK:
        sys.exit(f'error: default_hooks.visualization is {hook.get("type")!r}, expected {VISUALIZATION_HOOK!r}')
    hook.update(
        draw=True,
        draw_test=True,
        show=args.show,
        wait_time=args.wait_time,
        test_out_dir=None if args.show_dir is None else osp.abspath(args.show_dir))


def add_prediction_dump(cfg: Config, args: argparse.Namespace) -> None:
    """Append ``DumpBEVSegPredictions`` to the test evaluator for ``--out`` (a new list: the config may
    share one object between val and test evaluators)."""
    if args.out is None:
        return
    evaluator = cfg.get('test_evaluator')
    metrics = copy.deepcopy(list(evaluator) if isinstance(evaluator, (list, tuple)) else [evaluator])
    metrics.append(dict(type='DumpBEVSegPredictions', out_file_path=osp.abspath(args.out), with_probs=args.out_probs))
    cfg.test_evaluator = metrics


def main(argv=None) -> None:
    args = parse_args(argv)
    check_outputs(args)
    cfg = load_tool_config(args)
    if not osp.isfile(args.checkpoint):
        sys.exit(f'error: checkpoint not found: {args.checkpoint!r}')
    cfg.load_from = args.checkpoint
    trigger_visualization_hook(cfg, args)
    add_prediction_dump(cfg, args)
    runner = Runner.from_cfg(cfg) if 'runner_type' not in cfg else RUNNERS.build(cfg)
    metrics = runner.test()
    if args.out_metrics and runner.rank == 0:
        write_json_atomic(args.out_metrics, {key: float(value) for key, value in metrics.items()}, indent=2)


if __name__ == '__main__':
    with distributed_process_group_closed_at_exit():
        main()
