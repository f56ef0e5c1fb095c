"""Each baseline's CPU config trains with the real mmengine Runner on the synthetic world and evaluates.

A few iterations at a tiny input size: every logged loss term is finite, the training-time validation
reports per-class IoUs (teacher and student for Mean Teacher) including the config's ``save_best`` key,
and the test loop evaluates the other network (the student, CPS's network_2)
or, for the single-network methods, the same one again.
"""
import math
from pathlib import Path

import pytest
import torch
from mmengine.config import Config
from mmengine.hooks import Hook
from mmengine.runner import Runner

from projects.SemiBEVSeg.semibevseg.experiments.config_derivation import replace_data_roots, set_input_size

REPO_ROOT = Path(__file__).resolve().parents[3]
TRAIN_ITERS = 2
# (W, H) about a third of nuScenes' 800 x 600 per axis; PON's depth bands follow the input's focal length
# (630 px at 800 wide, so about 200 px here).
TINY_INPUT = (256, 192)
TINY_FOCAL_LENGTH = 200.0
CONFIGS = {
    'mean-teacher': 'configs/baselines/mean-teacher_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
    'pi-model': 'configs/baselines/pi-model_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
    'cps': 'configs/baselines/cps_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
    'unimatch': 'configs/baselines/unimatch_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py',
}


def tiny_config(path: str, converted: dict, work_dir: Path) -> Config:
    cfg = Config.fromfile(str(REPO_ROOT / path))
    labeled, unlabeled = cfg.train_dataloader.dataset.datasets
    labeled.ann_file, unlabeled.ann_file = converted['labeled_info'], converted['unlabeled_info']
    for loader in ('train_dataloader', 'val_dataloader', 'test_dataloader'):
        replace_data_roots(cfg[loader], converted['data_root'])
        set_input_size(cfg[loader], TINY_INPUT)
    for loader in ('val_dataloader', 'test_dataloader'):
        cfg[loader].dataset.ann_file = converted['val_info']
        cfg[loader].dataset.indices = 2  # the first images of the val scene keep both evaluations short
    for loader in ('train_dataloader', 'val_dataloader', 'test_dataloader'):
        # One process, no workers: the 2-core test machine is shared.
        cfg[loader].num_workers = 0
        cfg[loader].persistent_workers = False
    segmentor = cfg.model.get('segmentor', cfg.model)
    segmentor.view_transformer.reference_focal_length = TINY_FOCAL_LENGTH
    cfg.train_cfg.max_iters = TRAIN_ITERS
    cfg.train_cfg.val_interval = TRAIN_ITERS
    cfg.default_hooks.logger.interval = 1
    cfg.log_processor.window_size = 1
    cfg.visualizer = dict(
        type='Visualizer', vis_backends=[dict(type='LocalVisBackend')], name=f'visualizer-{work_dir.name}')
    cfg.log_level = 'WARNING'  # no per-parameter initialisation report
    cfg.work_dir = str(work_dir)
    return cfg


@pytest.mark.parametrize('method', list(CONFIGS))
def test_cpu_config_trains_and_both_evaluations_run(method: str, converted_synthetic: dict, tmp_path: Path) -> None:
    torch.set_num_threads(1)
    cfg = tiny_config(CONFIGS[method], converted_synthetic, tmp_path / method)
    save_best = cfg.default_hooks.checkpoint.save_best
    # No checkpoints: each one formats the whole config (yapf), seconds per file on the shared machine.
    cfg.default_hooks.checkpoint = None
    runner = Runner.from_cfg(cfg)
    logged = []
    runner.register_hook(LossRecorder(logged))
    runner.train()

    assert len(logged) == TRAIN_ITERS
    for step in logged:
        assert any('loss' in name for name in step)
        assert all(math.isfinite(value) for value in step.values()), step
    model = runner.model
    prefixes = ('teacher/', 'student/') if method == 'mean-teacher' else ('', )
    for prefix in prefixes:
        miou = runner.message_hub.get_scalar(f'val/{prefix}mIoU').current()
        assert 0.0 <= miou <= 1.0
        runner.message_hub.get_scalar(f'val/{prefix}IoU_drivable_area')
    # CheckpointHook's save_best key is one of the validation metrics.
    runner.message_hub.get_scalar(f'val/{save_best}')

    # The test loop: the other network where there is one, otherwise the evaluated one again.
    if method == 'mean-teacher':
        model.semi_test_cfg['predict_on'] = 'student'
    elif method == 'cps':
        model.semi_test_cfg['predict_on'] = 'network_2'
    metrics = runner.test()
    assert 0.0 <= metrics['mIoU'] <= 1.0 and 'IoU_car' in metrics
    same_network = {'mean-teacher': 'val/student/mIoU', 'pi-model': 'val/mIoU', 'unimatch': 'val/mIoU'}
    if method in same_network:
        assert metrics['mIoU'] == pytest.approx(runner.message_hub.get_scalar(same_network[method]).current())


class LossRecorder(Hook):
    """Keeps each training iteration's logged loss terms as floats."""

    def __init__(self, logged: list) -> None:
        self.logged = logged

    def after_train_iter(self, runner: Runner, batch_idx: int, data_batch=None, outputs=None) -> None:
        self.logged.append({name: float(value) for name, value in outputs.items()})
