"""Mixed labeled / unlabeled batches: the split, and semi_train_cfg.sup_weight in every semi segmentor."""
from typing import Callable

import pytest
import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample
from mmdet3d.utils import register_all_modules
from test_cps_segmentor import cps_cfg
from test_pi_model_segmentor import pi_cfg
from test_semi_bev_segmentor import make_batch, semi_cfg
from test_unimatch_segmentor import unimatch_cfg

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
from projects.SemiBEVSeg.semibevseg.models.segmentors.mixed_batch import split_batch

SUP_WEIGHT = 0.25


def test_split_batch_keeps_batch_order_and_names_a_sample_without_is_labeled() -> None:
    samples = make_batch(labeled=(False, True, False, True))['data_samples']
    assert split_batch(samples) == ([1, 3], [0, 2])
    samples[2] = Det3DDataSample(metainfo=dict(img_path='img_2.jpg'))
    with pytest.raises(ValueError, match=r"data sample 2 \(img_2.jpg\) has no metainfo 'is_labeled'"):
        split_batch(samples)


@pytest.mark.parametrize(
    'make_cfg', [semi_cfg, cps_cfg, pi_cfg, unimatch_cfg], ids=['mean-teacher', 'cps', 'pi-model', 'unimatch'])
def test_sup_weight_scales_the_supervised_terms_and_nothing_else(make_cfg: Callable[..., dict]) -> None:
    register_all_modules(init_default_scope=True)
    losses = {}
    for weight in (1.0, SUP_WEIGHT):
        torch.manual_seed(0)
        model = MODELS.build(make_cfg(semi_train_cfg=dict(sup_weight=weight)))
        model.init_weights()
        model.train()
        torch.manual_seed(1)  # the same random perturbations for both weights
        losses[weight] = model(**model.data_preprocessor(make_batch(labeled=(True, False)), training=True), mode='loss')
    reference, weighted = losses[1.0], losses[SUP_WEIGHT]
    assert set(weighted) == set(reference) and any(name.startswith('sup_') for name in reference)
    for name, value in reference.items():
        expected = SUP_WEIGHT * value if name.startswith('sup_') else value
        torch.testing.assert_close(weighted[name], expected)
