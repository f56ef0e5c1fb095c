"""BEVSegMetric against hand-computed counts, and counts summed over two real (gloo) ranks."""
import json
import math
import os
import socket

import numpy as np
import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp
from mmengine.structures import PixelData

from projects.SemiBEVSeg.semibevseg.evaluation import BEVSegMetric

CLASSES = ('a', 'b', 'c')
# 4 rows (z centres 1.25 .. 2.75 m) x 3 columns; near = rows 0-1, far = rows 2-3.
GRID = dict(x_min=-0.75, x_max=0.75, z_min=1.0, z_max=3.0, resolution=0.5)


def cells(points, shape=(4, 3)) -> np.ndarray:
    mask = np.zeros(shape, dtype=bool)
    for row, col in points:
        mask[row, col] = True
    return mask


def sample(gt: dict, pred: dict, invalid=(), probs: bool = False) -> dict:
    label = torch.from_numpy(np.stack([cells(gt.get(name, ())) for name in CLASSES]))
    predicted = torch.from_numpy(np.stack([cells(pred.get(name, ())) for name in CLASSES]))
    valid = torch.from_numpy(~cells(invalid))[None]
    pred_field = dict(label=predicted)
    if probs:
        pred_field['probs'] = torch.where(predicted, 0.7, 0.3)
    # mmengine's Evaluator hands each data sample to the metric as a dict.
    return dict(gt_bev_seg=PixelData(label=label, valid=valid).to_dict(), pred_bev_seg=pred_field)


# Hand counts (TP, FP, FN): a: TP (0,0),(1,1); FP (2,2) ((3,0) is invalid); FN (0,1) -> 2/4.
#                          b: no ground truth, one FP -> nan, not in mIoU.
#                          c: FN (2,0),(2,1) ((3,0) invalid) -> 0.
HAND_SAMPLE = sample(
    gt=dict(a=[(0, 0), (0, 1), (1, 1)], c=[(2, 0), (2, 1), (3, 0)]),
    pred=dict(a=[(0, 0), (1, 1), (2, 2), (3, 0)], b=[(1, 0)]),
    invalid=[(3, 0)],
    probs=True)


def make_metric(**kwargs) -> BEVSegMetric:
    return BEVSegMetric(class_names=CLASSES, bev_grid=GRID, **kwargs)


def test_counts_and_ious_match_hand_computation() -> None:
    metric = make_metric(threshold=None, depth_ranges=dict(near=(1.0, 2.0), far=(2.0, 3.0)))
    metric.process({}, [HAND_SAMPLE])
    np.testing.assert_array_equal(metric.results[0][0], [[2, 0, 0], [1, 1, 0], [1, 0, 2]])  # all: TP/FP/FN
    result = metric.evaluate(1)
    assert result['IoU_a'] == pytest.approx(0.5)
    assert math.isnan(result['IoU_b'])
    assert result['IoU_c'] == 0.0
    assert result['mIoU'] == pytest.approx(0.25)  # over a and c, the classes with ground truth
    assert result['near_IoU_a'] == pytest.approx(2 / 3) and math.isnan(result['near_IoU_c'])
    assert result['near_mIoU'] == pytest.approx(2 / 3)
    assert math.isnan(result['far_IoU_a']) and result['far_IoU_c'] == 0.0 and result['far_mIoU'] == 0.0


def test_threshold_applies_to_probabilities() -> None:
    strict = make_metric(threshold=0.8)
    strict.process({}, [HAND_SAMPLE])
    assert strict.evaluate(1)['IoU_a'] == 0.0  # nothing above 0.8: a's three cells become FN
    default = make_metric()
    default.process({}, [HAND_SAMPLE])
    assert default.evaluate(1)['mIoU'] == pytest.approx(0.25)


def test_per_class_table_is_logged(tmp_path) -> None:
    from mmengine.logging import MMLogger
    log_file = tmp_path / 'metric.log'
    MMLogger.get_instance('bev_seg_metric_table', log_file=str(log_file), log_level='INFO')
    metric = make_metric()
    metric.process({}, [HAND_SAMPLE])
    metric.evaluate(1)
    lines = [line.split() for line in log_file.read_text().splitlines()]
    assert ['a', '50.00'] in lines and ['b', '-'] in lines and ['c', '0.00'] in lines
    assert ['mIoU', '25.00'] in lines


# Two ranks: rank 0 predicts class a well on a big area, rank 1 badly on a small one.
RANK_SAMPLES = [
    [
        sample(
            gt=dict(a=[(r, c) for r in range(4) for c in range(3)]),
            pred=dict(a=[(r, c) for r in range(4) for c in range(3)]))
    ],  # TP 12
    [sample(gt=dict(a=[(0, 0), (0, 1)]), pred=dict(a=[(0, 1), (1, 1), (1, 2)]))],  # TP 1, FP 2, FN 1
]


def _rank_main(rank: int, port: int, out_dir: str) -> None:
    dist.init_process_group('gloo', init_method=f'tcp://127.0.0.1:{port}', rank=rank, world_size=2)
    try:
        metric = make_metric(threshold=None)
        metric.process({}, RANK_SAMPLES[rank])
        result = metric.evaluate(size=2)
        with open(os.path.join(out_dir, f'rank{rank}.json'), 'w') as f:
            json.dump(result, f)
    finally:
        dist.destroy_process_group()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def test_two_ranks_sum_counts_instead_of_averaging_ious(tmp_path) -> None:
    mp.spawn(_rank_main, args=(free_port(), str(tmp_path)), nprocs=2, join=True)
    results = [json.loads((tmp_path / f'rank{r}.json').read_text()) for r in range(2)]
    summed_iou = 13 / (13 + 2 + 1)
    assert results[0]['IoU_a'] == pytest.approx(summed_iou)
    assert results[1]['IoU_a'] == pytest.approx(summed_iou)  # every rank gets the same answer
    averaged = (12 / 12 + 1 / 4) / 2
    assert abs(summed_iou - averaged) > 0.1
    single = make_metric(threshold=None)
    single.process({}, RANK_SAMPLES[0] + RANK_SAMPLES[1])
    assert single.evaluate(2)['IoU_a'] == pytest.approx(results[0]['IoU_a'])


def test_bad_inputs_are_named() -> None:
    metric = make_metric()
    with pytest.raises(ValueError, match='no gt_bev_seg'):
        metric.process({}, [dict(pred_bev_seg=HAND_SAMPLE['pred_bev_seg'])])
    with pytest.raises(ValueError, match='holds no row'):
        make_metric(depth_ranges=dict(beyond=(60.0, 70.0)))
    with pytest.raises(ValueError, match='needs pred_bev_seg.probs'):
        make_metric(threshold=0.5).process({}, [sample(gt={}, pred={})])
