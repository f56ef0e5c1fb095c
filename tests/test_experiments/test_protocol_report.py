"""The protocol report: mean ± std over seeds and paired differences to sup-only, one precision per pair."""
from typing import Optional

import pytest

from projects.SemiBEVSeg.semibevseg.experiments.protocol_report import markdown_report, summarize

CLASSES = ('drivable_area', 'car')


def _result(method: str, seed: int, miou: float, precision: Optional[str] = 'bfloat16', ratio: float = 0.1) -> dict:
    test = dict(mIoU=miou, IoU_drivable_area=miou + 0.1, IoU_car=miou - 0.1)
    return dict(
        run=f'{method}_{ratio}_seed{seed}',
        method=method,
        ratio=ratio,
        seed=seed,
        evaluated='network',
        precision=precision,
        final=dict(test=test),
        best_val=dict(test=test))


def test_cells_hold_mean_and_sample_std_over_seeds_and_per_seed_pairs() -> None:
    results = [
        _result('sup-only', 0, 0.20),
        _result('sup-only', 1, 0.22),
        _result('semibevseg', 0, 0.23),
        _result('semibevseg', 1, 0.23)
    ]
    summary = summarize(results, CLASSES, 'sup-only')
    base, method = summary['cells']
    assert base['method'] == 'sup-only' and 'paired_difference' not in base
    assert base['mIoU']['mean'] == pytest.approx(0.21) and base['mIoU']['std'] == pytest.approx(0.02**0.5 / 10)
    assert base['IoU']['car']['mean'] == pytest.approx(0.11)
    difference = method['paired_difference']
    assert difference['per_seed'] == pytest.approx({'0': 0.03, '1': 0.01})
    assert difference['mean'] == pytest.approx(0.02) and difference['n'] == 2


def test_runs_of_another_precision_are_never_paired_and_the_table_says_so() -> None:
    results = [
        _result('sup-only', 0, 0.20),
        _result('sup-only', 1, 0.22),
        _result('semibevseg', 0, 0.23),
        _result('semibevseg', 1, 0.30, precision='float32')
    ]
    summary = summarize(results, CLASSES, 'sup-only')
    difference = summary['cells'][1]['paired_difference']
    assert difference['per_seed'] == pytest.approx({'0': 0.03}) and difference['n'] == 1
    assert difference['not_paired_other_precision'] == [1]
    assert summary['cells'][1]['precision'] == {'0': 'bfloat16', '1': 'float32'}
    table = markdown_report(summary, CLASSES, 'protocol')
    assert '| semibevseg | network | bfloat16, float32 |' in table
    assert '0: +3.00, 1: other precision' in table
