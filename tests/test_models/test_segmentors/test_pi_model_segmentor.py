"""PiModelSegmentor: one network, both views with gradients, flipped K, flip-aligned MSE of probabilities."""
import copy

import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS
from mmdet3d.utils import register_all_modules
from mmengine.runner import load_checkpoint
from test_semi_bev_segmentor import (HEIGHT, WIDTH, make_batch, make_flip_equivariant, record_calls, semi_cfg,
                                     tiny_segmentor_cfg)

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
from projects.SemiBEVSeg.semibevseg.structures import flip_bev


def pi_cfg(**overrides) -> dict:
    cfg = dict(tiny_segmentor_cfg(), type='PiModelSegmentor', data_preprocessor=semi_cfg()['data_preprocessor'])
    cfg.update(overrides)
    return cfg


def build(**overrides) -> torch.nn.Module:
    register_all_modules(init_default_scope=True)
    torch.manual_seed(0)
    model = MODELS.build(pi_cfg(**overrides))
    model.init_weights()
    return model


def test_one_pass_sees_labeled_unlabeled_and_the_flipped_unlabeled_with_flipped_K() -> None:
    model = build()
    model.train()
    data = model.data_preprocessor(make_batch(labeled=(False, True, False, True)), training=True)
    original_K = [copy.deepcopy(sample.metainfo['cam2img']) for sample in data['data_samples']]
    imgs = data['inputs']['imgs'].clone()
    calls = record_calls(model, 'extract_bev_feature')
    losses = model(**data, mode='loss')
    assert set(losses) == {'sup_loss_dice', 'loss_seg_consistency'}
    assert len(calls) == 1
    seen_imgs, seen_K, img_shape = calls[0]['args']
    assert img_shape == (HEIGHT, WIDTH) and calls[0]['grad_enabled']
    labeled, unlabeled = [1, 3], [0, 2]
    torch.testing.assert_close(seen_imgs[:2], imgs[labeled])
    torch.testing.assert_close(seen_imgs[2:4], imgs[unlabeled])
    torch.testing.assert_close(seen_imgs[4:], imgs[unlabeled].flip(-1))
    K = np.array(original_K)
    np.testing.assert_allclose(seen_K[:4].numpy(), K[labeled + unlabeled], rtol=1e-6)
    flipped = K[unlabeled].copy()
    flipped[:, 0, 2] = WIDTH - flipped[:, 0, 2]
    np.testing.assert_allclose(seen_K[4:].numpy(), flipped, rtol=1e-6)
    # Nothing edited in place.
    assert [sample.metainfo['cam2img'] for sample in data['data_samples']] == original_K
    torch.testing.assert_close(data['inputs']['imgs'], imgs)


def test_consistency_is_the_flip_aligned_mse_and_trains_both_views() -> None:
    model = build()
    model.train()
    decoded = record_calls(model, 'decode_bev')
    losses = model(**model.data_preprocessor(make_batch(), training=True), mode='loss')
    logits = decoded[0]['output']  # 2 labeled, 2 unlabeled, 2 flipped unlabeled
    plain, flipped = logits[2:4].sigmoid(), logits[4:].sigmoid()
    torch.testing.assert_close(losses['loss_seg_consistency'], 5e-3 * ((flipped - flip_bev(plain))**2).mean())
    # Neither view is detached (unlike Mean Teacher): the consistency sends gradient into both, none into
    # the labeled images' logits.
    grad, = torch.autograd.grad(losses['loss_seg_consistency'], logits)
    assert grad[:2].abs().sum() == 0
    assert grad[2:4].abs().sum() > 0 and grad[4:].abs().sum() > 0
    # Both gradients are those of one symmetric term: d/d plain = -flip(d/d flipped) in probability space.
    dprobs = grad / (logits.sigmoid() * (1 - logits.sigmoid()))
    torch.testing.assert_close(dprobs[2:4], -flip_bev(dprobs[4:]), rtol=1e-4, atol=1e-9)


def test_consistency_vanishes_for_a_flip_equivariant_network() -> None:
    model = build()
    model.train()
    make_flip_equivariant(model)
    data = model.data_preprocessor(make_batch(labeled=(False, False)), training=True)
    decoded = record_calls(model, 'decode_bev')
    losses = model(**data, mode='loss')
    assert losses['loss_seg_consistency'].item() == pytest.approx(0.0, abs=1e-12)
    # Not trivially: the outputs are not mirror-symmetric (cx != W / 2), so the K of the flipped view and
    # the mirroring of the plain view's output both matter.
    plain = decoded[0]['output'][:2].sigmoid()
    assert ((plain - flip_bev(plain))**2).mean() > 1e-4


def test_supervised_term_is_the_networks_own_loss_and_batches_may_lack_either_part() -> None:
    model = build()
    model.eval()  # BatchNorm stem on running statistics: the labeled logits do not depend on the batch
    mixed = make_batch()
    losses = model(**model.data_preprocessor(copy.deepcopy(mixed), training=True), mode='loss')
    labeled_only = model.data_preprocessor(make_batch(labeled=(True, True)), training=True)
    expected = model.head.loss(
        model(**labeled_only, mode='tensor'),
        *[t for t in model.ground_truth(labeled_only['data_samples'])])['loss_dice']
    torch.testing.assert_close(losses['sup_loss_dice'], expected)
    assert set(model(**labeled_only, mode='loss')) == {'sup_loss_dice'}
    unlabeled_only = model.data_preprocessor(make_batch(labeled=(False, False)), training=True)
    assert set(model(**unlabeled_only, mode='loss')) == {'loss_seg_consistency'}


def test_a_supervised_checkpoint_loads_and_predicts_as_a_bev_segmentor(tmp_path) -> None:
    register_all_modules(init_default_scope=True)
    torch.manual_seed(1)
    supervised = MODELS.build(tiny_segmentor_cfg())
    torch.save(dict(meta=dict(), state_dict=supervised.state_dict()), tmp_path / 'sup.pth')
    model = build()
    load_checkpoint(model, str(tmp_path / 'sup.pth'), strict=True)
    supervised.eval()
    model.eval()
    data = model.data_preprocessor(make_batch(labeled=(True, False)), training=False)
    with torch.no_grad():
        samples = model(**copy.deepcopy(data), mode='predict')
        torch.testing.assert_close(samples[1].pred_bev_seg.probs, supervised(**data, mode='tensor')[1].sigmoid())


def test_perturbations_must_be_perturbations() -> None:
    with pytest.raises(TypeError, match='PiModelSegmentor perturbations must be BasePerturbation'):
        build(perturbations=[dict(type='BEVDiceLoss')])
