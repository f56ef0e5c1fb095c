"""The protocol report: mean ± std over seeds and paired differences to sup-only, one precision per pair."""
from typing import Optional

import pytest

from projects.SemiBEVSeg.semibevseg.experiments import PROTOCOL_METHODS, ProtocolMethod
from projects.SemiBEVSeg.semibevseg.experiments.protocol_report import (control_table, markdown_report,
                                                                        paper_ablation_table, summarize, training_table)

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
    # Paired t interval, 1 degree of freedom: 0.02 +- 12.706 * 0.01414 / sqrt(2).
    assert difference['ci95'] == pytest.approx([0.02 - 0.12706, 0.02 + 0.12706], abs=1e-5)
    assert '| semibevseg | +2.00 ± 1.41 | -10.71 to +14.71 | 0: +3.00, 1: +1.00 |' in markdown_report(
        summary, CLASSES, 'protocol')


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


def test_methods_stand_beside_the_paper_row_of_their_components() -> None:
    results = [
        _result('sup-only', 0, 0.18, 'float32'),
        _result('sup-only', 1, 0.20, 'float32'),
        _result('sup-only-cr', 0, 0.17, 'float32'),
        _result('semibevseg', 0, 0.21, 'float32'),
        _result('semibevseg-normalised', 0, 0.19, 'float32')
    ]
    summary = summarize(results, CLASSES, 'sup-only')
    lines = paper_ablation_table(summary, list(PROTOCOL_METHODS.values()), [0.05, 0.1])
    rows = {line.split('|')[5].strip(): line for line in lines if line.startswith('| x |')}
    assert list(rows) == list(PROTOCOL_METHODS)
    # The paper's sup-only row (14.8 / 17.3), then its number and difference for every other row it has.
    assert rows[
        'sup-only'] == '| x |  |  |  | sup-only | 14.8 (paper) | - | - | 17.3 (paper) | 19.00 ± 1.41 (n=2) | - |'
    assert rows['sup-only-cr'] == ('| x |  |  | x | sup-only-cr | 17.5, +2.7 (paper) | - | - | 19.2, +1.9 (paper) '
                                   '| 17.00 (n=1) | -1.00 (n=1) |')
    assert rows['mean-teacher'] == ('| x | x |  |  | mean-teacher | 15.4, +0.6 (paper) | - | - | 17.8, +0.5 (paper) '
                                    '| - | - |')
    assert rows['semibevseg'].startswith(
        '| x | x | x | x | semibevseg | 18.1, +3.3 (paper) | - | - | 20.1, +2.8 (paper) '
        '| 21.00 (n=1) | +3.00 (n=1) |')
    # A method beyond the paper shares the method's components but never the paper's numbers.
    assert rows['semibevseg-normalised'] == ('| x | x | x | x | semibevseg-normalised | beyond the paper | - | - | '
                                             'beyond the paper | 19.00 (n=1) | +1.00 (n=1) |')
    table = markdown_report(summary, CLASSES, 'protocol', tables=[lines])
    assert table.index("Beside the paper's component ablation") > table.index('Paired per-seed difference')


def test_a_method_with_an_unknown_component_is_refused_naming_it() -> None:
    with pytest.raises(ValueError, match=r"method 'typo': unknown components \['L_cs'\]"):
        ProtocolMethod(name='typo', config='typo.py', description='', components=('L_sup', 'L_cs'))


def test_every_control_is_a_method_of_the_grid_with_a_subset_of_its_components() -> None:
    """A control is the method one step below: in the grid, never itself, its components among the method's."""
    with_control = [method for method in PROTOCOL_METHODS.values() if method.control]
    assert {method.name for method in with_control} == set(PROTOCOL_METHODS) - {'sup-only'}
    for method in with_control:
        control = PROTOCOL_METHODS[method.control]
        assert control.name != method.name and set(control.components) <= set(method.components)
    assert PROTOCOL_METHODS['semibevseg'].control == 'sup-only-cr-ema'


def test_each_method_stands_beside_its_paired_difference_to_its_control() -> None:
    results = [
        _result('sup-only', 0, 0.18, 'float32'),
        _result('sup-only', 1, 0.20, 'float32'),
        _result('sup-only-cr', 0, 0.17, 'float32'),
        _result('sup-only-cr', 1, 0.21, 'float32'),
        _result('sup-only-cr-ema', 0, 0.175, 'float32'),
        _result('sup-only-cr-ema', 1, 0.20, 'bfloat16'),
        _result('semibevseg', 0, 0.19, 'float32'),
        _result('mean-teacher', 0, 0.30, 'float32', ratio=0.05)
    ]
    summary = summarize(results, CLASSES, 'sup-only', list(PROTOCOL_METHODS.values()))
    cells = {(cell['method'], cell['ratio']): cell for cell in summary['cells']}
    # results.json holds what the table prints: the difference to the control, beside the one to sup-only.
    ema = cells[('sup-only-cr-ema', 0.1)]
    assert ema['control_difference']['baseline'] == 'sup-only-cr'
    assert ema['control_difference']['per_seed'] == pytest.approx({'0': 0.005})
    assert ema['paired_difference']['per_seed'] == pytest.approx({'0': -0.005})
    assert 'control_difference' not in cells[('sup-only', 0.1)]
    assert 'control_difference' not in cells[('mean-teacher', 0.05)]
    lines = control_table(summary, list(PROTOCOL_METHODS.values()), [0.05, 0.1])
    rows = {
        line.split('|')[1].strip(): line
        for line in lines if line.split('|')[1:2] != [] and line.split('|')[1].strip() in PROTOCOL_METHODS
    }
    assert list(rows) == [name for name in PROTOCOL_METHODS if name != 'sup-only']
    # Two pairs: the t interval has 1 degree of freedom, t = 12.71, times std / sqrt(2) = 1.41 / 1.41.
    assert rows['sup-only-cr'] == ('| sup-only-cr | sup-only | conjoint rotation | - | - | - | +0.00 ± 1.41 (n=2) | '
                                   '-12.71 to +12.71 | 0: -1.00, 1: +1.00 |')
    assert cells[('sup-only-cr', 0.1)]['control_difference']['ci95'] == pytest.approx([-0.1271, 0.1271], abs=1e-4)
    # Against sup-only + CR, not sup-only; the bfloat16 seed is named, not paired; one pair has no interval.
    assert rows['sup-only-cr-ema'].endswith('| - | - | - | +0.50 (n=1) | - | 0: +0.50, 1: other precision |')
    assert ema['control_difference']['ci95'] is None
    assert rows['semibevseg'].endswith('| - | - | - | +1.50 (n=1) | - | 0: +1.50 |')
    # No control run at that ratio: nothing to pair.
    assert rows['mean-teacher'].endswith('| - | - | - | - | - | - |')
    assert control_table(summary, [PROTOCOL_METHODS['sup-only']], [0.1]) == []
    table = markdown_report(summary, CLASSES, 'protocol', tables=[lines])
    assert table.index('What each step adds') > table.index('Paired per-seed difference')


def test_a_control_without_its_step_is_refused() -> None:
    with pytest.raises(ValueError, match="method 'half': a control needs the step"):
        ProtocolMethod(name='half', config='half.py', description='', control='sup-only')


def test_every_run_shows_its_validation_curve_and_last_interval() -> None:
    """The last interval's gain and supervised loss are what say whether a run's curve had flattened."""
    teacher = dict(
        _result('semibevseg', 0, 0.19, 'float32'),
        evaluated='teacher',
        best_val=dict(iter=800, selected_on='teacher/mIoU', test={}),
        curves=dict(
            validation=[
                {
                    'iter': 400,
                    'teacher/mIoU': 0.10,
                    'student/mIoU': 0.2
                },
                {
                    'iter': 800,
                    'teacher/mIoU': 0.125,
                    'student/mIoU': 0.3
                },
                {
                    'iter': 1200,
                    'teacher/mIoU': 0.12,
                    'student/mIoU': 0.4
                },
            ],
            # Only the losses after iteration 800 up to 1200 are the last interval's.
            supervised_loss=[{
                'iter': 800,
                'supervised_loss': 5.0
            }, {
                'iter': 810,
                'supervised_loss': 0.8
            }, {
                'iter': 1200,
                'supervised_loss': 0.9
            }, {
                'iter': 1210,
                'supervised_loss': 7.0
            }],
            seconds_per_iter=2.184))
    untrained = dict(
        _result('sup-only', 0, 0.2),
        best_val=dict(selected_on='mIoU', test={}),
        curves=dict(validation=[{
            'iter': 400,
            'mIoU': 0.07
        }], supervised_loss=[]))
    lines = training_table([teacher, untrained])
    assert lines[-2] == '| semibevseg_0.1_seed0 | teacher | 10.00, 12.50, 12.00 | -0.50 | 0.850 | 2.18 | 800 |'
    assert lines[-1] == '| sup-only_0.1_seed0 | network | 7.00 | - | - | - | - |'
    assert training_table([]) == []
