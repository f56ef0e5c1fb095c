"""Sup-only never trains longer than the semi-supervised run it is compared with (issue 17, defect 3).

Every nuScenes sup-only config (``*_sup-<ratio>-nus-bevseg.py``) has a semi counterpart of the same view
transformer and ratio, and trains exactly its iterations and lr schedule: 25 epochs of
``ceil(unlabeled / 32)`` iterations, the value both read from ``_base_/schedules/nus-bevseg-iters-per-epoch.py``.
"""
import glob
import os.path as osp
import re

import pytest
from mmengine.config import Config

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
CONFIG_ROOT = osp.join(REPO_ROOT, 'configs')
SUP_ONLY = sorted(
    path for path in glob.glob(osp.join(CONFIG_ROOT, '**', '*_sup-*-nus-bevseg.py'), recursive=True)
    if 'synthetic' not in path)
# Labeled images of the PON nuScenes train split at ratio p: 698 scenes x int(40 p) keyframes x 6 cameras.
NUM_TRAIN, NUM_SCENES, NUM_CAMERAS = 168048, 698, 6


def relative(path: str) -> str:
    return osp.relpath(path, REPO_ROOT)


def semi_counterpart(path: str) -> str:
    """``pon/pon_r50..._sup-p`` -> ``semibevseg/semibevseg_pon_r50..._semi-p``; BEVFormer likewise."""
    name = osp.basename(path).replace('_sup-', '_semi-')
    if name.startswith('pon_bevformer-vt_'):
        return osp.join(CONFIG_ROOT, 'bevformer', 'semibevseg_' + name[len('pon_'):])
    return osp.join(CONFIG_ROOT, 'semibevseg', 'semibevseg_' + name)


def ratio_of(path: str) -> str:
    return re.search(r'_(?:sup|semi)-([0-9.]+)-nus-bevseg\.py$', path).group(1)


def test_every_view_transformer_has_its_sup_only_configs() -> None:
    names = {osp.basename(path) for path in SUP_ONLY}
    for ratio in ('0.025', '0.05', '0.1', '0.2', '0.4', '0.5'):
        assert f'pon_r50-fpn_8xb4-25e_sup-{ratio}-nus-bevseg.py' in names
        assert f'pon_bevformer-vt_r50-fpn_8xb4-25e_sup-{ratio}-nus-bevseg.py' in names


@pytest.mark.parametrize('path', SUP_ONLY, ids=relative)
def test_sup_only_trains_no_longer_than_its_semi_counterpart(path: str) -> None:
    counterpart = semi_counterpart(path)
    assert osp.isfile(counterpart), f'{relative(path)} has no semi counterpart {relative(counterpart)}'
    sup, semi = Config.fromfile(path), Config.fromfile(counterpart)
    ratio = ratio_of(path)
    assert ratio_of(counterpart) == ratio and f'labeled-{ratio}.json' in sup.train_dataloader.dataset.ann_file
    assert sup.train_cfg.max_iters <= semi.train_cfg.max_iters
    # The reference's protocol: the same iterations, lr steps and evaluation points as the semi run.
    assert sup.train_cfg.max_iters == semi.train_cfg.max_iters
    assert sup.param_scheduler == semi.param_scheduler
    assert sup.train_cfg.val_interval == semi.train_cfg.val_interval == sup.default_hooks.checkpoint.interval
    # ... and the same labeled images per iteration: 8 GPUs x 4 labeled (semi: 4 of each 8).
    assert sup.train_dataloader.batch_size == semi.train_dataloader.batch_size // 2


@pytest.mark.parametrize('path', SUP_ONLY, ids=relative)
def test_the_shared_iterations_are_25_epochs_over_the_unlabeled_set(path: str) -> None:
    cfg = Config.fromfile(path)
    ratio = ratio_of(path)
    num_unlabeled = NUM_TRAIN - NUM_SCENES * int(float(ratio) * 40) * NUM_CAMERAS
    iters_per_epoch = -(-num_unlabeled // 32)
    assert cfg.semi_iters_per_epoch[ratio] == iters_per_epoch
    assert cfg.train_cfg.max_iters == 25 * iters_per_epoch
    (scheduler, ) = cfg.param_scheduler
    assert scheduler.milestones == [15 * iters_per_epoch] and scheduler.end == 25 * iters_per_epoch
    assert scheduler.gamma == 0.5


def test_the_fully_supervised_run_keeps_25_epochs_over_all_images() -> None:
    cfg = Config.fromfile(osp.join(CONFIG_ROOT, 'pon', 'pon_r50-fpn_8xb4-25e_nus-bevseg.py'))
    # One epoch is what the DataLoader gives: 8 GPUs x 21,006 images (DefaultSampler) in batches of 4, the last
    # one short (no drop_last): ceil(168,048 / 32) = 5,252 iterations.
    iters_per_epoch = -(-NUM_TRAIN // 32)
    assert iters_per_epoch == 5252 and not cfg.train_dataloader.get('drop_last', False)
    assert cfg.train_cfg.max_iters == 25 * iters_per_epoch
    assert cfg.param_scheduler[0].milestones == [15 * iters_per_epoch]
