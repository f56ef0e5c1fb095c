"""The shortened config the quickstart trains from (experiments.config_derivation), for every method."""
import json
import os.path as osp

import pytest

from projects.SemiBEVSeg.semibevseg.experiments.config_derivation import (derive_short_run_config, scale_ema_horizon,
                                                                          set_input_size)

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))

SEMI_CONFIG = osp.join(REPO_ROOT, 'configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')
CPS_CONFIG = osp.join(REPO_ROOT, 'configs/baselines/cps_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')


@pytest.fixture
def data_root(tmp_path) -> str:
    """A data root whose val info holds 10 samples (only its length is read)."""
    with open(tmp_path / 'semibevseg_infos_val.json', 'w') as stream:
        json.dump(dict(metainfo={}, data_list=[dict(sample_data_token=str(i)) for i in range(10)]), stream)
    return str(tmp_path)


def test_validation_and_test_subsets_are_separate(data_root: str) -> None:
    cfg = derive_short_run_config(
        SEMI_CONFIG, data_root, max_iters=200, val_interval=50, vis_interval=10, val_samples=4, test_samples=None)
    assert cfg.val_dataloader.dataset.indices == [0, 3, 6, 9]  # spread over the split, both ends included
    assert 'indices' not in cfg.test_dataloader.dataset  # the final evaluation sees the whole split
    cfg = derive_short_run_config(SEMI_CONFIG, data_root, 200, 50, 10, val_samples=None, test_samples=2)
    assert 'indices' not in cfg.val_dataloader.dataset and cfg.test_dataloader.dataset.indices == [0, 9]


def test_schedule_and_teacher_horizon_follow_the_shorter_run(data_root: str) -> None:
    cfg = derive_short_run_config(
        SEMI_CONFIG, data_root, max_iters=200, val_interval=50, vis_interval=10, cfg_options={'randomness.seed': 3})
    assert (cfg.train_cfg.max_iters, cfg.train_cfg.val_interval, cfg.randomness.seed) == (200, 50, 3)
    assert cfg.param_scheduler[0].milestones == [150] and cfg.param_scheduler[0].end == 200  # 1500 / 2000 of it
    (teacher_hook, ) = [hook for hook in cfg.custom_hooks if hook.type == 'EMAWarmupMeanTeacherHook']
    # 0.99 ** (2000 / 200): the ramp's ceiling makes the teacher average the same fraction of the run.
    assert teacher_hook.max_decay == pytest.approx(0.99**10) and 'momentum' not in teacher_hook
    roots = [cfg.val_dataloader.dataset.data_root, *(d.data_root for d in cfg.train_dataloader.dataset.datasets)]
    assert all(root == data_root + '/' for root in roots)
    assert cfg.default_hooks.checkpoint.interval == 50 and cfg.default_hooks.logger.log_metric_by_epoch is False


def test_methods_without_a_teacher_hook_get_the_panels_hook(data_root: str) -> None:
    cfg = derive_short_run_config(CPS_CONFIG, data_root, max_iters=20, val_interval=10, vis_interval=5)
    assert [hook.type for hook in cfg.custom_hooks] == ['BEVSegVisualizationHook']
    assert cfg.custom_hooks[0].interval == 5


def test_bad_schedule_is_refused(data_root: str) -> None:
    with pytest.raises(ValueError, match='1 <= val_interval <= max_iters'):
        derive_short_run_config(SEMI_CONFIG, data_root, max_iters=10, val_interval=20, vis_interval=1)


def test_constant_decay_teacher_and_weight_average_hooks_are_scaled_the_same_way() -> None:
    hook = dict(type='mmdet.MeanTeacherHook', momentum=0.01)
    scale_ema_horizon(hook, 10.0)
    assert hook['momentum'] == pytest.approx(1 - 0.99**10)
    average = dict(type='EMAHook', ema_type='MomentumAnnealingEMA', momentum=0.01, gamma=1)
    scale_ema_horizon(average, 10.0)
    assert average == dict(
        type='EMAHook', ema_type='MomentumAnnealingEMA', momentum=pytest.approx(1 - 0.99**10), gamma=1)
    other = dict(type='BEVSegVisualizationHook', interval=3)
    scale_ema_horizon(other, 10.0)
    assert other == dict(type='BEVSegVisualizationHook', interval=3)


def test_input_size_reaches_every_resize_of_every_loader(data_root: str) -> None:
    cfg = derive_short_run_config(SEMI_CONFIG, data_root, max_iters=20, val_interval=10)
    loaders = [cfg.train_dataloader, cfg.val_dataloader, cfg.test_dataloader]
    # Two labeled / unlabeled training sets, validation and test: one Resize3D each.
    assert sum(set_input_size(loader, (200, 150)) for loader in loaders) == 4
    datasets = [*cfg.train_dataloader.dataset.datasets, cfg.val_dataloader.dataset, cfg.test_dataloader.dataset]
    scales = [step.scale for dataset in datasets for step in dataset.pipeline if step.type == 'Resize3D']
    assert scales == [(200, 150)] * 4
