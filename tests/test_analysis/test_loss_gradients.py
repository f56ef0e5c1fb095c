"""loss_gradient_norms: each term's gradient norm, measured on the trained network, scaled with its weight."""
import copy
import importlib.util
import os
import subprocess
import sys

import pytest
import torch
from mmdet3d.registry import MODELS

from projects.SemiBEVSeg.semibevseg.analysis import (loss_gradient_norms, mean_over_batches, trained_parameters,
                                                     unlabeled_gradient_under_autocast)
from projects.SemiBEVSeg.semibevseg.analysis.loss_gradients import SUPERVISED_TOTAL, UNLABELED_TOTAL

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))


def _load_segmentor_test_helpers():
    """The toy Mean Teacher of the segmentor tests (loaded by path: a site package is also named tests)."""
    path = os.path.join(REPO_ROOT, 'tests', 'test_models', 'test_segmentors', 'test_semi_bev_segmentor.py')
    spec = importlib.util.spec_from_file_location('semi_bev_segmentor_test_helpers', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_helpers = _load_segmentor_test_helpers()
build, make_batch, tiny_segmentor_cfg = _helpers.build, _helpers.make_batch, _helpers.tiny_segmentor_cfg


def test_terms_and_their_sums_are_measured_on_the_student() -> None:
    model = build()
    model.train()
    norms = loss_gradient_norms(model, make_batch())
    assert {'sup_loss_dice', 'loss_seg_consistency', 'loss_feature_consistency', SUPERVISED_TOTAL,
            UNLABELED_TOTAL} <= set(norms)
    assert norms[SUPERVISED_TOTAL]['ratio_to_supervised'] == pytest.approx(1.0)
    # The teacher follows by EMA: only the student's parameters count, and nothing is accumulated in them.
    assert trained_parameters(model) == [p for p in model.student.parameters() if p.requires_grad]
    assert all(p.grad is None for p in model.parameters())
    # The supervised sum's norm is that of the gradient a backward of the summed supervised terms gives.
    losses = model(**model.data_preprocessor(make_batch(), training=True), mode='loss')
    sum(value for name, value in losses.items() if name.startswith('sup_')).backward()
    expected = torch.stack([p.grad.pow(2).sum() for p in trained_parameters(model) if p.grad is not None]).sum().sqrt()
    assert norms[SUPERVISED_TOTAL]['grad_norm'] == pytest.approx(float(expected), rel=1e-4)


def test_a_term_s_gradient_norm_scales_with_its_weight() -> None:
    paper, heavier = build(), build(feature_consistency_loss=dict(type='mmdet.MSELoss', loss_weight=2e-2))
    paper.train()
    heavier.train()
    batch = make_batch()
    paper_norms = loss_gradient_norms(paper, copy.deepcopy(batch))
    heavier_norms = loss_gradient_norms(heavier, copy.deepcopy(batch))
    assert heavier_norms['loss_feature_consistency']['grad_norm'] == pytest.approx(
        100 * paper_norms['loss_feature_consistency']['grad_norm'], rel=1e-3)
    assert heavier_norms['loss_seg_consistency']['grad_norm'] == pytest.approx(
        paper_norms['loss_seg_consistency']['grad_norm'], rel=1e-3)


def test_a_supervised_model_has_no_unlabeled_terms() -> None:
    torch.manual_seed(0)
    model = MODELS.build(dict(tiny_segmentor_cfg(), data_preprocessor=build().data_preprocessor))
    model.train()
    norms = loss_gradient_norms(model, make_batch(labeled=(True, True)))
    assert UNLABELED_TOTAL not in norms and norms[SUPERVISED_TOTAL]['grad_norm'] > 0


def test_means_skip_terms_a_batch_lacks() -> None:
    means = mean_over_batches([
        dict(a=dict(value=1.0, grad_norm=2.0)),
        dict(a=dict(value=3.0, grad_norm=4.0), b=dict(value=5.0, grad_norm=6.0))
    ])
    assert means == dict(a=dict(value=2.0, grad_norm=3.0, batches=2), b=dict(value=5.0, grad_norm=6.0, batches=1))


def test_tool_refuses_zero_batches_and_names_a_missing_checkpoint() -> None:
    tool = os.path.join(REPO_ROOT, 'tools', 'analysis_tools', 'loss_gradients.py')
    config = os.path.join(REPO_ROOT, 'configs', 'semibevseg',
                          'semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')
    result = subprocess.run([sys.executable, tool, config, '--batches', '0'], capture_output=True, text=True)
    assert result.returncode != 0 and '--batches must be at least 1, got 0' in result.stderr
    result = subprocess.run([sys.executable, tool, config, '--checkpoint', 'nope.pth'],
                            capture_output=True,
                            text=True,
                            cwd=REPO_ROOT)
    assert result.returncode != 0 and "checkpoint file not found: 'nope.pth'" in result.stderr


def test_bfloat16_rounds_away_an_unlabeled_gradient_far_below_the_supervised_one() -> None:
    """The mechanism behind the protocol's float32: bfloat16 weight gradients keep a 8-bit mantissa."""
    measured = {}
    for weight in (1e-3, 1.0):
        torch.manual_seed(0)
        model = build(
            seg_consistency_loss=dict(type='mmdet.MSELoss', loss_weight=weight),
            feature_consistency_loss=dict(type='mmdet.MSELoss', loss_weight=weight / 10))
        model.train()
        measured[weight] = unlabeled_gradient_under_autocast(model, make_batch(), torch.bfloat16)
    small, matched = measured[1e-3], measured[1.0]
    assert small['ratio_to_supervised'] < 3e-3 and matched['ratio_to_supervised'] > 0.3
    # ~1e-3 of the supervised gradient: most of it is lost; comparable to it: it arrives (bfloat16 forward noise).
    assert small['relative_error'] > 0.5 and small['cosine'] < 0.8
    assert matched['relative_error'] < 0.1 and matched['cosine'] > 0.99
    assert all(p.grad is None for p in model.parameters())


def test_the_autocast_measurement_needs_labeled_and_unlabeled_images() -> None:
    model = build()
    model.train()
    with pytest.raises(ValueError, match='needs a batch with labeled and unlabeled images'):
        unlabeled_gradient_under_autocast(model, make_batch(labeled=(True, True)), torch.bfloat16)
