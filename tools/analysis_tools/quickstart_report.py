"""Report folder of trained runs: per-class IoU side by side, training curves, BEV panels, metrics JSON.

Each ``--run`` names a trained model: its work dir (for the logs), config, checkpoint and the metrics JSON
that ``tools/test.py --out-metrics`` wrote. The first run is the baseline the others are compared with.

Writes into ``--out-dir``:
    metrics.json          per run: test mIoU and every per-class IoU, best / final validation mIoU
    iou_table.txt         the side-by-side per-class table (also printed)
    training_curves.png   supervised loss, unlabeled losses, validation mIoU (teacher and student)
    panels/compare_*.png  camera, ground truth and every run's prediction for a few validation samples
    panels/hook/*.png     the last BEVSegVisualizationHook panels of each run

Example:
    python tools/analysis_tools/quickstart_report.py --out-dir work_dirs/quickstart/report \
        --run sup-only work_dirs/quickstart/sup-only configs/...py work_dirs/.../iter_300.pth m1.json \
        --run semibevseg work_dirs/quickstart/semibevseg configs/...py work_dirs/.../iter_300.pth m2.json
"""
import argparse
import glob
import json
import math
import os
import os.path as osp
import re
import shutil
import sys
from collections import OrderedDict
from typing import Dict, List, Optional, Sequence

import numpy as np

from projects.SemiBEVSeg.semibevseg.experiments.training_curves import load_scalars, miou_keys, plot_curves
from projects.SemiBEVSeg.semibevseg.fileio import write_image_atomic, write_json_atomic, write_text_atomic


class ReportInputError(ValueError):
    """A missing or malformed input file; the message names it."""


# What one quickstart comparison can and cannot show; it is printed with every report.
QUICKSTART_CONCLUSION = (
    'What to conclude: this is one seed, a few hundred iterations, on validation images of a small world; it '
    'shows that every part runs end to end and how the runs compare at this budget, not whether a method beats '
    'sup-only (for that, the held-out-scene protocol with 3 seeds: tools/experiments/compare.py, docs/results.md).')


def _finite_or_none(value: float) -> Optional[float]:
    return None if value is None or (isinstance(value, float) and math.isnan(value)) else float(value)


def read_test_metrics(path: str, class_names: Sequence[str]) -> Dict:
    """``mIoU`` and ``IoU`` per class from a ``tools/test.py --out-metrics`` JSON (keys may carry a branch prefix)."""
    if not osp.isfile(path):
        raise ReportInputError(f'metrics file not found: {path!r}')
    with open(path) as handle:
        try:
            metrics = json.load(handle)
        except json.JSONDecodeError as error:
            raise ReportInputError(f'metrics file {path!r} is not JSON: {error}') from None
    plain = {key.split('/')[-1]: value for key, value in metrics.items()}
    missing = [key for key in ['mIoU'] + [f'IoU_{name}' for name in class_names] if key not in plain]
    if missing:
        raise ReportInputError(f'metrics file {path!r} lacks {missing}; write it with tools/test.py --out-metrics')
    return dict(
        mIoU=_finite_or_none(plain['mIoU']),
        IoU=OrderedDict((name, _finite_or_none(plain[f'IoU_{name}'])) for name in class_names))


def validation_summary(val_records: List[dict]) -> Dict:
    """Best and final validation mIoU per key (``mIoU`` or ``teacher/mIoU`` / ``student/mIoU``)."""
    summary = {}
    for key in miou_keys(val_records):
        points = [(r['iter'], r[key]) for r in val_records if key in r and not math.isnan(r[key])]
        if points:
            best = max(points, key=lambda point: point[1])
            summary[key] = dict(
                best=best[1],
                best_iter=best[0],
                final=points[-1][1],
                final_iter=points[-1][0],
                history=[dict(iter=i, value=v) for i, v in points])
    return summary


def format_table(runs: Dict[str, Dict], class_names: Sequence[str]) -> str:
    """Per-class IoU (%) of every run side by side, with the gain of the last run over the first."""
    names = list(runs)
    width = max(len(name) for name in list(class_names) + ['mIoU'])
    column = max(10, max(len(name) for name in names) + 1)
    show_gain = len(names) > 1
    header = f'{"class":<{width}}' + ''.join(f'{name:>{column}}' for name in names)
    header += f'{"gain":>8}' if show_gain else ''
    lines = [header, '-' * len(header)]

    def cell(value: Optional[float], size: int) -> str:
        return f'{"-":>{size}}' if value is None else f'{100 * value:{size}.2f}'

    def row(label: str, values: List[Optional[float]]) -> str:
        text = f'{label:<{width}}' + ''.join(cell(value, column) for value in values)
        if show_gain:
            gain = None if values[0] is None or values[-1] is None else values[-1] - values[0]
            text += '       -' if gain is None else f'{100 * gain:+8.2f}'
        return text

    for class_name in class_names:
        lines.append(row(class_name, [runs[name]['test']['IoU'][class_name] for name in names]))
    lines.append('-' * len(header))
    lines.append(row('mIoU', [runs[name]['test']['mIoU'] for name in names]))
    return '\n'.join(lines)


# ----------------------------------------------------------------------------------------------- panels
def load_model(config_path: str, checkpoint_path: str):
    """The config's model with the checkpoint (strict), in eval mode on the CPU."""
    from mmdet3d.registry import MODELS
    from mmengine.config import Config
    from mmengine.registry import init_default_scope
    from mmengine.runner import load_checkpoint

    if not osp.isfile(checkpoint_path):
        raise ReportInputError(f'checkpoint file not found: {checkpoint_path!r}')
    cfg = Config.fromfile(config_path)
    init_default_scope(cfg.get('default_scope', 'mmdet3d'))
    import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the project's modules)
    model = MODELS.build(cfg.model)
    load_checkpoint(model, checkpoint_path, map_location='cpu', strict=True, logger='silent')
    return cfg, model.eval()


def draw_panels(runs: Dict[str, Dict], out_dir: str, num_panels: int) -> List[str]:
    """Comparison panels for ``num_panels`` validation samples spread over the split."""
    import torch
    from mmdet3d.registry import DATASETS
    from mmengine.dataset import pseudo_collate

    from projects.SemiBEVSeg.semibevseg.visualization import draw_comparison_panel

    models = OrderedDict()
    for name, run in runs.items():
        models[name] = load_model(run['config'], run['checkpoint'])
    cfg = next(iter(models.values()))[0]
    dataset = DATASETS.build(cfg.test_dataloader.dataset)
    indices = np.unique(np.linspace(0, len(dataset) - 1, num=min(num_panels, len(dataset))).round().astype(int))
    written = []
    for index in indices:
        sample_batch = pseudo_collate([dataset[int(index)]])
        predictions = OrderedDict()
        with torch.no_grad():
            for name, (_, model) in models.items():
                predictions[name] = model.test_step(sample_batch)[0].pred_bev_seg.label
        sample = sample_batch['data_samples'][0]
        image = sample_batch['inputs']['img'][0].numpy().transpose(1, 2, 0)[..., ::-1]  # BGR -> RGB
        panel = draw_comparison_panel(
            np.ascontiguousarray(image),
            sample.gt_bev_seg.label,
            sample.gt_bev_seg.valid,
            predictions,
            title=f'val sample {index}: {sample.metainfo.get("camera", "")} '
            f'{sample.metainfo.get("sample_data_token", "")}')
        path = osp.join(out_dir, f'compare_{index:04d}.png')
        write_image_atomic(path, panel, rgb=True)
        written.append(path)
    return written


def copy_hook_panels(name: str, work_dir: str, out_dir: str) -> List[str]:
    """Copy the panels of the last step the visualization hook drew (``<name>_<step>.png``)."""
    files = glob.glob(osp.join(work_dir, '*', 'vis_data', 'vis_image', '*.png'))
    steps = {}
    for path in files:
        match = re.match(r'(.+)_(\d+)\.png$', osp.basename(path))
        if match:
            steps.setdefault(int(match.group(2)), []).append(path)
    if not steps:
        return []
    os.makedirs(out_dir, exist_ok=True)
    copied = []
    for path in sorted(steps[max(steps)]):
        target = osp.join(out_dir, f'{name}_{osp.basename(path)}')
        shutil.copyfile(path, target)
        copied.append(target)
    return copied


# ------------------------------------------------------------------------------------------------- main
def build_report(run_args: List[List[str]], out_dir: str, num_panels: int, title: Optional[str] = None) -> Dict:
    """Write the report folder; returns the metrics dict written to ``metrics.json``."""
    from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES

    runs, curves = OrderedDict(), OrderedDict()
    for name, work_dir, config, checkpoint, metrics_path in run_args:
        for label, path in (('config', config), ('checkpoint', checkpoint)):
            if not osp.isfile(path):
                raise ReportInputError(f'--run {name}: {label} file not found: {path!r}')
        try:
            train, val = load_scalars(work_dir)
        except (FileNotFoundError, ValueError) as error:
            raise ReportInputError(f'--run {name}: {error}') from None
        curves[name] = (train, val)
        runs[name] = dict(
            work_dir=work_dir,
            config=config,
            checkpoint=checkpoint,
            test=read_test_metrics(metrics_path, BEV_CLASSES),
            validation=validation_summary(val),
            iterations=train[-1]['iter'] if train else 0)
    table = format_table(runs, BEV_CLASSES)
    names = list(runs)
    report = OrderedDict(classes=list(BEV_CLASSES), baseline=names[0], runs=runs)
    if len(names) > 1 and runs[names[0]]['test']['mIoU'] is not None and runs[names[-1]]['test']['mIoU'] is not None:
        report['mIoU_gain'] = runs[names[-1]]['test']['mIoU'] - runs[names[0]]['test']['mIoU']
    report['conclusion'] = QUICKSTART_CONCLUSION
    os.makedirs(out_dir, exist_ok=True)
    write_text_atomic(osp.join(out_dir, 'iou_table.txt'), table + '\n')
    plot_curves(curves, osp.join(out_dir, 'training_curves.png'), title)
    panels = draw_panels(runs, osp.join(out_dir, 'panels'), num_panels) if num_panels > 0 else []
    hook_panels = [
        path for name, run in runs.items()
        for path in copy_hook_panels(name, run['work_dir'], osp.join(out_dir, 'panels', 'hook'))
    ]
    report['files'] = dict(
        table='iou_table.txt',
        curves='training_curves.png',
        panels=[osp.relpath(p, out_dir) for p in panels],
        hook_panels=[osp.relpath(p, out_dir) for p in hook_panels])
    write_json_atomic(osp.join(out_dir, 'metrics.json'), report, indent=2)
    print('Per-class IoU (%) on the validation split, final checkpoints' +
          (f' (gain: {names[-1]} - {names[0]})' if len(names) > 1 else ''))
    print(table)
    for name, run in runs.items():
        for key, value in run['validation'].items():
            print(f'{name:>12} {key:<13} best {100 * value["best"]:6.2f} (iter {value["best_iter"]}), '
                  f'final {100 * value["final"]:6.2f} (iter {value["final_iter"]})')
    print(QUICKSTART_CONCLUSION)
    print(f'report: {out_dir} (metrics.json, iou_table.txt, training_curves.png, '
          f'{len(panels)} comparison panels, {len(hook_panels)} hook panels)')
    return report


def main(argv: Sequence[str] = None) -> None:
    parser = argparse.ArgumentParser(description='report folder of trained BEV segmentation runs')
    parser.add_argument('--out-dir', required=True)
    parser.add_argument(
        '--run',
        nargs=5,
        action='append',
        required=True,
        metavar=('NAME', 'WORK_DIR', 'CONFIG', 'CHECKPOINT', 'METRICS'),
        help='a trained run; the first is the baseline')
    parser.add_argument('--num-panels', type=int, default=4, help='validation samples to draw (0: none)')
    parser.add_argument('--title', help='title of the curves figure')
    args = parser.parse_args(argv)
    names = [run[0] for run in args.run]
    if len(set(names)) != len(names):
        parser.error(f'--run names must differ, got {names}')
    try:
        build_report(args.run, args.out_dir, args.num_panels, args.title)
    except ReportInputError as error:
        sys.exit(f'quickstart_report.py: error: {error}')


if __name__ == '__main__':
    main()
