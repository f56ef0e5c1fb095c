"""Shared pytest fixtures.

The synthetic world fixture comes first: it is the base of every data test (built once per session).
"""
from typing import Callable

import pytest

# The tiny world every data test shares: two scenes (two locations, one train and one val scene) of three
# keyframes, six cameras and the lidar each.
SYNTHETIC_TEST_WORLD = dict(num_scenes=2, samples_per_scene=3, seed=0)


@pytest.fixture(scope='session')
def synthetic_dataroot(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Path of a tiny synthetic nuScenes dataroot (``v1.0-mini`` tables, maps, images, lidar, split)."""
    from projects.SemiBEVSeg.semibevseg.datasets.synthetic import generate_synthetic_world
    root = tmp_path_factory.mktemp('synthetic-nuscenes')
    generate_synthetic_world(str(root), workers=1, version='v1.0-mini', **SYNTHETIC_TEST_WORLD)
    return str(root)


# Converted synthetic world (labels, infos, splits): the input of dataset, tool and model tests.
CONVERTED_LABEL_RATIO = 0.05  # int(0.05 * 40) = 2 of the 3 keyframes of each train scene are labeled


def link_dataroot(source: str, target: str) -> str:
    """A dataroot at ``target`` whose entries link to ``source``'s, so conversions can write into it."""
    import os
    os.makedirs(target, exist_ok=True)
    for name in os.listdir(source):
        os.symlink(os.path.join(source, name), os.path.join(target, name))
    return target


@pytest.fixture(scope='session')
def converted_synthetic(synthetic_dataroot: str, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The synthetic world converted in place (exact labels) plus labeled/unlabeled splits.

    Returns a dict: ``data_root`` (dataroot holding ``bev_labels/`` and the info files, so info paths are
    relative to it), ``train_info``, ``val_info``, ``labeled_info``, ``unlabeled_info``, ``label_ratio``,
    ``summary`` (of ``convert_nuscenes``).
    """
    import os.path as osp

    from projects.SemiBEVSeg.semibevseg.datasets.converters import convert_nuscenes, split_labeled
    root = link_dataroot(synthetic_dataroot, str(tmp_path_factory.mktemp('converted-synthetic')))
    summary = convert_nuscenes(root, 'v1.0-mini', root, workers=1, progress=False)
    splits = split_labeled(osp.join(root, 'semibevseg_infos_train.json'), [CONVERTED_LABEL_RATIO])
    split = splits['0.05']
    return dict(
        data_root=root,
        train_info=osp.join(root, 'semibevseg_infos_train.json'),
        val_info=osp.join(root, 'semibevseg_infos_val.json'),
        labeled_info=split['labeled'],
        unlabeled_info=split['unlabeled'],
        label_ratio=CONVERTED_LABEL_RATIO,
        summary=summary)


@pytest.fixture
def mmengine_messages():
    """Messages logged through mmengine's current logger during the test, in order.

    mmengine's stream handler writes to the ``sys.stdout`` of the moment the logger was created, which
    pytest's ``capsys`` no longer sees once an earlier test created it; a handler of our own sees every record.
    """
    import logging

    from mmengine.logging import MMLogger

    messages = []

    class Recorder(logging.Handler):

        def emit(self, record: logging.LogRecord) -> None:
            messages.append(record.getMessage())

    logger, handler = MMLogger.get_current_instance(), Recorder()
    logger.addHandler(handler)
    yield messages
    logger.removeHandler(handler)


@pytest.fixture
def fused_group_norm_kernel() -> None:
    """Skip where no C++ compiler exists; where one does, fail if the fused GroupNorm kernel does not build."""
    import os
    import shutil

    from projects.SemiBEVSeg.semibevseg.models.layers import fused_group_norm_available
    if shutil.which(os.environ.get('CXX', 'c++')) is None:
        pytest.skip('no C++ compiler: the fused GroupNorm kernel cannot be built here')
    assert fused_group_norm_available(), 'the fused GroupNorm kernel did not build on this machine'


@pytest.fixture
def run_benchmark() -> Callable[..., dict]:
    """``run_benchmark('train_step.py', '--iters', '1')``: a benchmarks/ script's printed JSON report.

    The script runs as a user runs it (a subprocess from the repository root) and must exit 0.
    """
    import json
    import os.path as osp
    import subprocess
    import sys
    repo_root = osp.abspath(osp.join(osp.dirname(__file__), '..'))

    def run(script: str, *args: str) -> dict:
        completed = subprocess.run([sys.executable, osp.join(repo_root, 'benchmarks', script), *args],
                                   cwd=repo_root,
                                   capture_output=True,
                                   text=True,
                                   timeout=600)
        assert completed.returncode == 0, completed.stderr[-2000:]
        return json.loads(completed.stdout[completed.stdout.index('{'):])

    return run
