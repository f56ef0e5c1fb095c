"""UniMatchSegmentor: weak view makes detached, confidence-masked labels for two strong views and a dropout stream."""
import copy

import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS
from mmdet3d.utils import register_all_modules
from test_semi_bev_segmentor import make_batch, record_calls, semi_cfg, tiny_segmentor_cfg

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
from projects.SemiBEVSeg.semibevseg.models.losses import BEVPseudoLabelLoss
from projects.SemiBEVSeg.semibevseg.structures import flip_bev

UNSUPERVISED = ('loss_strong_view_1', 'loss_strong_view_2', 'loss_feature_perturbation')


def unimatch_cfg(**overrides) -> dict:
    cfg = dict(tiny_segmentor_cfg(), type='UniMatchSegmentor', data_preprocessor=semi_cfg()['data_preprocessor'])
    cfg.update(overrides)
    return cfg


def build(**overrides) -> torch.nn.Module:
    register_all_modules(init_default_scope=True)
    torch.manual_seed(0)
    model = MODELS.build(unimatch_cfg(**overrides))
    model.init_weights()
    return model


def test_one_pass_sees_labeled_weak_and_two_different_strong_views_with_unchanged_K() -> None:
    model = build()
    model.train()
    data = model.data_preprocessor(make_batch(labeled=(False, True, False, True)), training=True)
    original_K = np.array([sample.metainfo['cam2img'] for sample in data['data_samples']])
    imgs = data['inputs']['imgs'].clone()
    calls = record_calls(model, 'extract_bev_feature')
    losses = model(**data, mode='loss')
    assert set(losses) == {'sup_loss_dice', *UNSUPERVISED, 'confident_ratio'}
    assert len(calls) == 1
    seen_imgs, seen_K, _ = calls[0]['args']
    labeled, unlabeled = [1, 3], [0, 2]
    assert seen_imgs.shape[0] == 2 + 3 * 2
    torch.testing.assert_close(seen_imgs[:2], imgs[labeled])
    torch.testing.assert_close(seen_imgs[2:4], imgs[unlabeled])  # the weak view is the image as loaded
    strong_1, strong_2 = seen_imgs[4:6], seen_imgs[6:]
    assert not torch.allclose(strong_1, imgs[unlabeled]) and not torch.allclose(strong_1, strong_2)
    # Photometric strong views keep the geometry: every view carries its image's own K.
    np.testing.assert_allclose(seen_K.numpy(), original_K[labeled + unlabeled + unlabeled + unlabeled], rtol=1e-6)
    torch.testing.assert_close(data['inputs']['imgs'], imgs)


def test_streams_learn_from_the_detached_weak_prediction_with_unimatch_weights() -> None:
    model = build()
    model.train()
    decoded = record_calls(model, 'decode_bev')
    losses = model(**model.data_preprocessor(make_batch(), training=True), mode='loss')
    logits = decoded[0]['output']  # 2 labeled, 2 weak, 2 strong 1, 2 strong 2, 2 feature-perturbed
    assert logits.shape[0] == 10
    weak, strong_1, strong_2, feature = logits[2:4], logits[4:6], logits[6:8], logits[8:]
    reference = BEVPseudoLabelLoss(threshold=0.5, confidence_threshold=0.95, criterion='bce', loss_weight=1e-3)
    target = weak.sigmoid()
    torch.testing.assert_close(losses['loss_strong_view_1'], 0.25 * reference(strong_1, target))
    torch.testing.assert_close(losses['loss_strong_view_2'], 0.25 * reference(strong_2, target))
    torch.testing.assert_close(losses['loss_feature_perturbation'], 0.5 * reference(feature, target))
    confident = torch.maximum(target, 1 - target) >= 0.95
    assert losses['confident_ratio'].item() == pytest.approx(confident.float().mean().item())
    # The weak view is the teacher: no unsupervised loss sends gradient into its logits.
    unsupervised = sum(losses[name] for name in UNSUPERVISED)
    grad, = torch.autograd.grad(unsupervised, logits)
    assert grad[:4].abs().sum() == 0
    for stream in (grad[4:6], grad[6:8], grad[8:]):
        assert stream.abs().sum() > 0
        # Entries below the confidence threshold are ignored.
        assert (stream[~confident] == 0).all()


def test_feature_stream_decodes_the_weak_features_with_channel_dropout() -> None:
    model = build()
    model.train()
    features = record_calls(model, 'extract_bev_feature')
    decoded = record_calls(model, 'decode_bev')
    model(**model.data_preprocessor(make_batch(labeled=(False, False, False)), training=True), mode='loss')
    weak_feature = features[0]['output'][:3]
    dropped = decoded[0]['args'][0][-3:]  # the decoder input of the feature stream
    kept = dropped.flatten(2).abs().sum(-1) > 0  # B x C: channels that survived
    assert 0 < kept.float().mean() < 1
    torch.testing.assert_close(dropped[kept], 2.0 * weak_feature[kept])  # Dropout2d(0.5) rescales by 2
    torch.testing.assert_close(dropped[~kept], torch.zeros_like(dropped[~kept]))


def test_a_geometric_strong_view_moves_its_pseudo_labels_with_it() -> None:
    model = build(
        strong_perturbations=[dict(type='HorizontalFlipPerturbation')],
        pseudo_label_loss=dict(type='BEVPseudoLabelLoss', loss_weight=1.0))
    model.train()
    decoded = record_calls(model, 'decode_bev')
    calls = record_calls(model, 'extract_bev_feature')
    data = model.data_preprocessor(make_batch(labeled=(False, False)), training=True)
    losses = model(**data, mode='loss')
    logits = decoded[0]['output']
    _, seen_K, _ = calls[0]['args']
    width = data['inputs']['imgs'].shape[-1]
    torch.testing.assert_close(seen_K[2:4, 0, 2], width - seen_K[:2, 0, 2])
    target = flip_bev(logits[:2].sigmoid())
    torch.testing.assert_close(losses['loss_strong_view_1'], 0.25 * BEVPseudoLabelLoss()(logits[2:4], target))
    # The feature stream stays in the weak view's frame.
    torch.testing.assert_close(losses['loss_feature_perturbation'],
                               0.5 * BEVPseudoLabelLoss()(logits[6:], logits[:2].sigmoid()))


def test_supervised_term_and_evaluation_are_the_bev_segmentors() -> None:
    model = build()
    model.eval()
    labeled = model.data_preprocessor(make_batch(labeled=(True, True)), training=True)
    losses = model(**copy.deepcopy(labeled), mode='loss')
    assert set(losses) == {'sup_loss_dice'}
    logits = model(**labeled, mode='tensor')
    expected = model.head.loss(logits, *model.ground_truth(labeled['data_samples']))['loss_dice']
    torch.testing.assert_close(losses['sup_loss_dice'], expected)


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match='feature_dropout'):
        build(feature_dropout=1.0)
    with pytest.raises(ValueError, match='stream_weights'):
        build(stream_weights=(0.5, 0.5))
    with pytest.raises(TypeError, match='UniMatchSegmentor.strong perturbations'):
        build(strong_perturbations=[dict(type='BEVDiceLoss')])
