"""What every training config shares: an iteration-based schedule whose logs and checkpoints count iterations,
and CPU configs that compare methods at equal losses."""
import glob
import os.path as osp

import pytest
from mmengine.config import Config

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
TRAINING_CONFIGS = sorted(path for path in glob.glob(osp.join(REPO_ROOT, 'configs', '**', '*.py'), recursive=True)
                          if '_base_' not in path)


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
