"""benchmarks/train_step.py --profile: where a training step's CPU time goes, by kind of op."""
import os.path as osp
import sys
from typing import Callable

import pytest

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
sys.path.insert(0, osp.join(REPO_ROOT, 'benchmarks'))
import train_step  # noqa: E402


@pytest.mark.parametrize('name, kind', [('aten::mkldnn_convolution', 'convolution'),
                                        ('aten::convolution_backward', 'convolution'),
                                        ('aten::native_group_norm_backward', 'normalisation'),
                                        ('aten::copy_', 'copy_cast'), ('aten::_to_copy', 'copy_cast'),
                                        ('aten::grid_sampler_2d_backward', 'grid_sample'),
                                        ('aten::add_', 'elementwise'), ('aten::threshold_backward', 'elementwise'),
                                        ('aten::_foreach_mul_', 'elementwise'), ('aten::addmm', 'other'),
                                        ('aten::copy_something_else', 'other'), ('Optimizer.step#Adam.step', 'other')])
def test_op_kind_sorts_profiler_names_into_the_kinds_a_reader_compares(name: str, kind: str) -> None:
    assert train_step.op_kind(name) == kind


def test_profile_reports_self_time_by_kind_and_the_top_ops(run_benchmark: Callable[..., dict]) -> None:
    """The CPU config's step, tiny input: convolutions and GroupNorm appear, the kinds add up, ops sorted."""
    report = run_benchmark('train_step.py', '--config', 'configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py',
                           '--profile', '--input-size', '128', '96', '--iters', '1', '--warmup', '0', '--infer-iters',
                           '1', '--threads', '1', '--batch-sizes', '1')
    assert report['profile'] is True
    profile = report['results'][0]['profile']
    assert profile['iters'] == 1
    assert {'convolution', 'normalisation'} <= set(profile['by_kind'])
    assert sum(profile['by_kind'].values()) == pytest.approx(profile['self_cpu_seconds_per_iter'], abs=1e-3)
    seconds = [op['self_cpu_seconds_per_iter'] for op in profile['top_ops']]
    assert seconds == sorted(seconds, reverse=True) and len(seconds) == 12
    assert all(op['kind'] == train_step.op_kind(op['name']) for op in profile['top_ops'])
