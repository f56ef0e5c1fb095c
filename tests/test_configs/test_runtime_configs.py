"""What every training config shares: an iteration-based schedule whose logs and checkpoints count iterations,
and CPU configs that compare methods at equal losses."""
import glob
import os.path as osp

import pytest
from mmengine.config import Config

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
TRAINING_CONFIGS = sorted(
    path for path in glob.glob(osp.join(REPO_ROOT, 'configs', '**', '*.py'), recursive=True) if '_base_' not in path)


@pytest.mark.parametrize('path', TRAINING_CONFIGS, ids=lambda path: osp.relpath(path, REPO_ROOT))
def test_logs_count_iterations(path: str) -> None:
    cfg = Config.fromfile(path)
    assert cfg.train_cfg.type == 'IterBasedTrainLoop'
    # Validation metrics logged at their iteration, so training curves put them on the loss's axis.
    assert cfg.default_hooks.logger.log_metric_by_epoch is False and cfg.log_processor.by_epoch is False
    assert cfg.default_hooks.checkpoint.by_epoch is False


def test_cpu_method_configs_train_the_sup_only_head_losses() -> None:
    sup_only = Config.fromfile(osp.join(REPO_ROOT, 'configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py'))
    semi = sorted(glob.glob(osp.join(REPO_ROOT, 'configs', '*', '*r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')))
    assert len(semi) == 6  # Semi-BEVseg (PON and 3D-to-2D VT) and the four baselines
    for path in semi:
        model = Config.fromfile(path).model
        segmentor = model.get('segmentor', model)
        assert segmentor.head.loss == sup_only.model.head.loss, osp.basename(path)


@pytest.mark.parametrize(
    'path', [path for path in TRAINING_CONFIGS if '_1xb2-2k_' in path], ids=lambda path: osp.basename(path))
def test_cpu_configs_iterations_follow_the_cpu_schedule(path: str) -> None:
    # Every CPU config (sup-only, Semi-BEVseg, the baselines, both view transformers) trains the schedule of
    # _base_/schedules/cpu-adam-lr1e-3_2k.py: lr step at 3/4 of the run, a validation and checkpoint per interval.
    cfg = Config.fromfile(path)
    assert cfg.train_cfg.max_iters == cfg.cpu_max_iters == 2000
    assert cfg.cpu_lr_step == cfg.cpu_max_iters * 3 // 4
    scheduler, = cfg.param_scheduler
    assert scheduler.end == cfg.train_cfg.max_iters and scheduler.milestones == [cfg.cpu_lr_step]
    assert cfg.train_cfg.val_interval == cfg.default_hooks.checkpoint.interval == cfg.cpu_val_interval


@pytest.mark.parametrize(
    'path', [path for path in TRAINING_CONFIGS if '-25e_' in path], ids=lambda path: osp.relpath(path, REPO_ROOT))
def test_epoch_configs_iterations_derive_from_iters_per_epoch(path: str) -> None:
    cfg = Config.fromfile(path)
    iters_per_epoch = cfg.iters_per_epoch
    assert cfg.train_cfg.max_iters == cfg.num_epochs * iters_per_epoch
    scheduler, = cfg.param_scheduler
    assert scheduler.end == cfg.train_cfg.max_iters and scheduler.milestones == [cfg.lr_step_epoch * iters_per_epoch]
    assert cfg.train_cfg.val_interval == cfg.default_hooks.checkpoint.interval == iters_per_epoch
