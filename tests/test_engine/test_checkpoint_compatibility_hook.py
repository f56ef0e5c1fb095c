"""A checkpoint from another model is refused with a message naming what does not fit; a supervised
checkpoint still warm-starts the semi-supervised model."""
import os
from types import SimpleNamespace

import pytest
from mmdet3d.registry import MODELS
from mmengine.config import Config
from mmengine.registry import init_default_scope

from projects.SemiBEVSeg.semibevseg.engine import CheckpointCompatibilityHook

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
PON_CPU = os.path.join(REPO_ROOT, 'configs', 'pon', 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py')
SEMI_CPU = os.path.join(REPO_ROOT, 'configs', 'semibevseg',
                        'semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')
BEVFORMER_CPU = os.path.join(REPO_ROOT, 'configs', 'bevformer',
                             'pon_bevformer-vt_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py')


def build(path: str, **model_overrides):
    init_default_scope('mmdet3d')
    cfg = Config.fromfile(path)
    cfg.model.update(model_overrides)
    return MODELS.build(cfg.model)


@pytest.fixture(scope='module')
def pon_checkpoint() -> dict:
    return dict(meta=dict(iter=1), state_dict=build(PON_CPU).state_dict())


def check(model, checkpoint: dict) -> None:
    CheckpointCompatibilityHook().after_load_checkpoint(SimpleNamespace(model=model, _load_from='pon.pth'), checkpoint)


def test_matching_checkpoint_passes(pon_checkpoint: dict) -> None:
    check(build(PON_CPU), pon_checkpoint)


def test_supervised_checkpoint_fits_teacher_and_student(pon_checkpoint: dict) -> None:
    check(build(SEMI_CPU), pon_checkpoint)


def test_checkpoint_of_another_view_transformer_is_refused(pon_checkpoint: dict) -> None:
    with pytest.raises(
            ValueError,
            match=r'pon.pth does not fit BEVSegmentor: \d+ model entries are not in it '
            r"\(e.g. \['view_transformer"):
        check(build(BEVFORMER_CPU), pon_checkpoint)


def test_checkpoint_with_other_channels_is_refused(pon_checkpoint: dict) -> None:
    with pytest.raises(ValueError, match=r'have other shapes \(e.g. \[.decoder'):
        check(build(PON_CPU, decoder=dict(type='PONTopDownDecoder', in_channels=64, channels=64)), pon_checkpoint)
