"""benchmarks/optimizer_step.py: the config's optimiser step timed per torch implementation."""
import os.path as osp
import sys
from typing import Callable

from mmengine.config import Config

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
sys.path.insert(0, osp.join(REPO_ROOT, 'benchmarks'))
import optimizer_step  # noqa: E402


def test_settings_are_the_configs_optimiser_without_its_implementation_switch() -> None:
    config = Config(dict(optim_wrapper=dict(optimizer=dict(type='Adam', lr=1e-3, fused=True))))
    assert optimizer_step.optimizer_settings(config) == dict(type='Adam', lr=1e-3)


def test_times_each_implementation_of_the_cpu_configs_adam(run_benchmark: Callable[..., dict]) -> None:
    report = run_benchmark('optimizer_step.py', '--implementations', 'for-loop', 'fused', '--steps', '1', '--warmup',
                           '1', '--threads', '1')
    assert report['optimizer'] == dict(type='Adam', lr=1e-3)
    assert [run['implementation'] for run in report['runs']] == ['for-loop', 'fused']
    assert all(run['ms_per_step'] > 0 for run in report['runs'])
    assert report['parameter_tensors'] > 100 and 5 < report['parameters_millions'] < 50
