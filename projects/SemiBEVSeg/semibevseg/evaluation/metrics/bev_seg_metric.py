"""Multi-label BEV IoU: per-class TP / FP / FN summed over the split and over ranks."""
from collections import OrderedDict
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
import torch
from mmdet3d.registry import METRICS
from mmengine.evaluator import BaseMetric
from mmengine.logging import print_log

from ...structures import BEV_CLASSES, BEVGrid


def _field(element, key: str) -> torch.Tensor:
    """``element[key]`` for the dicts mmengine's Evaluator passes, ``element.key`` for a ``PixelData``."""
    return element[key] if isinstance(element, dict) else getattr(element, key)


@METRICS.register_module()
class BEVSegMetric(BaseMetric):
    """IoU per class ``TP / (TP + FP + FN)`` over valid cells, and mIoU over classes with ground truth.

    Each sample contributes integer counts; mmengine's ``collect_results`` gathers them from all ranks
    and :meth:`compute_metrics` sums them, so distributed evaluation equals single-process evaluation
    (the reference averaged per-rank IoUs instead). Classes without ground truth in the split get
    ``nan`` and stay out of the mIoU.

    Args:
        threshold: Probability above which a class counts as predicted, applied to
            ``pred_bev_seg.probs``; ``None`` uses the model's ``pred_bev_seg.label``.
        depth_ranges: Optional breakdown, e.g. ``dict(near=(1, 25), far=(25, 50))``: depth ``[z0, z1)`` in
            metres of the cell centres; adds ``<name>_mIoU`` and ``<name>_IoU_<class>`` keys.
        bev_grid: Label grid (dict), needed for the depth breakdown.
        class_names: Class names in channel order.
        collect_device: ``'cpu'`` or ``'gpu'`` for gathering across ranks.
        prefix: Optional prefix of the metric keys.
    """

    default_prefix: Optional[str] = None

    def __init__(self,
                 threshold: Optional[float] = 0.5,
                 depth_ranges: Optional[Dict[str, Tuple[float, float]]] = None,
                 bev_grid: dict = dict(),
                 class_names: Sequence[str] = BEV_CLASSES,
                 collect_device: str = 'cpu',
                 prefix: Optional[str] = None) -> None:
        super().__init__(collect_device=collect_device, prefix=prefix)
        self.threshold = threshold
        self.class_names = tuple(class_names)
        self.grid = BEVGrid(**bev_grid)
        self.depth_ranges = OrderedDict(all=None)
        z_centres = self.grid.z_centres()
        for name, (near, far) in (depth_ranges or {}).items():
            rows = (z_centres >= near) & (z_centres < far)
            if not rows.any():
                raise ValueError(f'BEVSegMetric.depth_ranges[{name!r}] = ({near}, {far}) holds no row of the '
                                 f'grid z in [{self.grid.z_min}, {self.grid.z_max}]')
            self.depth_ranges[name] = torch.from_numpy(rows)

    def _predicted(self, pred: dict) -> torch.Tensor:
        if self.threshold is None:
            return _field(pred, 'label').bool()
        if 'probs' not in pred:
            raise ValueError('BEVSegMetric(threshold=...) needs pred_bev_seg.probs; set threshold=None to use '
                             'pred_bev_seg.label')
        return _field(pred, 'probs') > self.threshold

    def process(self, data_batch: dict, data_samples: Sequence[dict]) -> None:
        """Count TP / FP / FN of each sample (each is ``R x 3 x C`` int64, ``R`` depth ranges).

        Args:
            data_batch: The batch from the dataloader (unused).
            data_samples: Model outputs as dicts with ``pred_bev_seg`` and ``gt_bev_seg``.
        """
        for index, sample in enumerate(data_samples):
            if 'gt_bev_seg' not in sample:
                raise ValueError(f'BEVSegMetric: sample {index} ({sample.get("img_path", "?")}) has no gt_bev_seg; '
                                 'evaluate on a labeled split')
            pred = self._predicted(sample['pred_bev_seg']).cpu()
            gt = sample['gt_bev_seg']
            label = _field(gt, 'label').bool().cpu()
            valid = _field(gt, 'valid').bool().cpu().reshape(label.shape[-2:])
            if pred.shape != label.shape or label.shape[0] != len(self.class_names):
                raise ValueError(f'BEVSegMetric: prediction {tuple(pred.shape)} and ground truth '
                                 f'{tuple(label.shape)} must both be {len(self.class_names)} x Z x X')
            counts = []
            for rows in self.depth_ranges.values():
                mask = valid if rows is None else valid & rows.view(-1, 1)
                p, t = pred & mask, label & mask
                counts.append(torch.stack([(p & t).sum((1, 2)), (p & ~t).sum((1, 2)), (~p & t).sum((1, 2))]))
            self.results.append(torch.stack(counts).to(torch.int64).numpy())

    def compute_metrics(self, results: List[np.ndarray]) -> Dict[str, float]:
        """Sum the counts of all samples (from all ranks) and turn them into IoUs.

        Returns:
            ``mIoU``, ``IoU_<class>`` for every class, and per depth range ``<name>_mIoU`` /
            ``<name>_IoU_<class>``.
        """
        totals = np.sum(np.stack(results), axis=0)  # R x 3 x C
        metrics, table = OrderedDict(), []
        for (name, _), (tp, fp, fn) in zip(self.depth_ranges.items(), totals):
            has_gt = (tp + fn) > 0
            iou = np.where(has_gt, tp / np.maximum(tp + fp + fn, 1), np.nan)
            key = '' if name == 'all' else f'{name}_'
            metrics[f'{key}mIoU'] = float(np.mean(iou[has_gt])) if has_gt.any() else float('nan')
            for class_name, value in zip(self.class_names, iou):
                metrics[f'{key}IoU_{class_name}'] = float(value)
            table.append((name, iou, metrics[f'{key}mIoU']))
        print_log('\n' + self.format_table(table), logger='current')
        return dict(metrics)

    def format_table(self, table: List[Tuple[str, np.ndarray, float]]) -> str:
        """Per-class IoU (%) table, one column per depth range; ``-`` marks classes without ground truth."""
        width = max(len(name) for name in self.class_names + ('mIoU', ))
        header = f'{"class":<{width}} ' + ' '.join(f'{name:>8}' for name, _, _ in table)
        lines = ['BEV segmentation IoU (%)', header, '-' * len(header)]

        def cell(value: float) -> str:
            return f'{"-":>8}' if np.isnan(value) else f'{100 * value:8.2f}'

        for index, class_name in enumerate(self.class_names):
            lines.append(f'{class_name:<{width}} ' + ' '.join(cell(iou[index]) for _, iou, _ in table))
        lines.append('-' * len(header))
        lines.append(f'{"mIoU":<{width}} ' + ' '.join(cell(miou) for _, _, miou in table))
        return '\n'.join(lines)
