"""CPSSegmentor: two independently initialised networks, each trained on the other's detached hard labels."""
import copy

import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS
from mmdet3d.utils import register_all_modules
from mmengine.runner import load_checkpoint
from test_semi_bev_segmentor import make_batch, record_calls, semi_cfg, tiny_segmentor_cfg

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
from projects.SemiBEVSeg.semibevseg.models.losses import BEVPseudoLabelLoss


def cps_cfg(**overrides) -> dict:
    cfg = dict(type='CPSSegmentor', segmentor=tiny_segmentor_cfg(), data_preprocessor=semi_cfg()['data_preprocessor'])
    cfg.update(overrides)
    return cfg


def build(seed: int = 0, **overrides) -> torch.nn.Module:
    register_all_modules(init_default_scope=True)
    torch.manual_seed(seed)
    model = MODELS.build(cps_cfg(**overrides))
    model.init_weights()
    return model


@pytest.fixture(scope='module')
def model() -> torch.nn.Module:
    return build()


def test_network_1_starts_as_a_lone_segmentor_of_the_same_seed_and_network_2_differs() -> None:
    register_all_modules(init_default_scope=True)
    torch.manual_seed(0)
    lone = MODELS.build(tiny_segmentor_cfg())
    lone.init_weights()
    after_lone = torch.rand(8)
    model = build(seed=0)
    # The global random stream is where a lone segmentor leaves it: network 2 used its own.
    torch.testing.assert_close(torch.rand(8), after_lone)
    for key, value in lone.state_dict().items():
        torch.testing.assert_close(model.network_1.state_dict()[key], value)
    differing = [
        key for key, value in model.network_2.state_dict().items()
        if value.dtype.is_floating_point and not torch.equal(value,
                                                             model.network_1.state_dict()[key])
    ]
    for part in ('backbone.conv1.weight', 'view_transformer.', 'decoder.'):
        assert any(key.startswith(part) for key in differing), part
    # Reproducible: the same seed gives the same second network.
    again = build(seed=0)
    for key, value in model.network_2.state_dict().items():
        torch.testing.assert_close(again.network_2.state_dict()[key], value)


def test_both_networks_see_the_same_images_with_their_own_K(model) -> None:
    model.train()
    data = model.data_preprocessor(make_batch(labeled=(False, True, True, False)), training=True)
    original_K = np.array([sample.metainfo['cam2img'] for sample in data['data_samples']])
    calls = [record_calls(network, 'extract_bev_feature') for network in (model.network_1, model.network_2)]
    losses = model(**data, mode='loss')
    assert set(losses) == {'sup_1_loss_dice', 'sup_2_loss_dice', 'loss_cps_1', 'loss_cps_2'}
    order = [1, 2, 0, 3]  # labeled first
    for network_calls in calls:
        imgs, K, _ = network_calls[0]['args']
        assert network_calls[0]['grad_enabled']
        torch.testing.assert_close(imgs, data['inputs']['imgs'][order])
        np.testing.assert_allclose(K.numpy(), original_K[order], rtol=1e-6)


def test_each_network_learns_from_the_others_hard_labels_and_sends_it_no_gradient() -> None:
    model = build()
    model.train()
    decoded = [record_calls(network, 'decode_bev') for network in (model.network_1, model.network_2)]
    losses = model(**model.data_preprocessor(make_batch(), training=True), mode='loss')
    logits_1, logits_2 = (calls[0]['output'] for calls in decoded)  # 2 labeled + 2 unlabeled each
    reference = BEVPseudoLabelLoss(threshold=0.5, criterion='bce', loss_weight=1e-3)
    torch.testing.assert_close(losses['loss_cps_1'], reference(logits_1[2:], logits_2[2:].sigmoid()))
    torch.testing.assert_close(losses['loss_cps_2'], reference(logits_2[2:], logits_1[2:].sigmoid()))
    # The label-making network is a constant: loss_cps_1 trains network 1 only, on unlabeled images only.
    grad_1, grad_2 = torch.autograd.grad(losses['loss_cps_1'], [logits_1, logits_2], allow_unused=True)
    assert grad_2 is None or grad_2.abs().sum() == 0
    assert grad_1[:2].abs().sum() == 0 and grad_1[2:].abs().sum() > 0
    losses['loss_cps_2'].backward()
    assert all(param.grad is None for param in model.network_1.parameters())
    assert model.network_2.head.classifier.weight.grad.abs().sum() > 0


def test_pseudo_labels_are_the_other_networks_thresholded_classes() -> None:
    model = build(pseudo_label_loss=dict(type='BEVPseudoLabelLoss', threshold=0.5, criterion='bce', loss_weight=1.0))
    model.train()
    labels = record_calls(model.pseudo_label_loss, 'pseudo_labels')
    decoded = record_calls(model.network_2, 'decode_bev')
    model(**model.data_preprocessor(make_batch(labeled=(False, False)), training=True), mode='loss')
    hard, confident = labels[0]['output']  # network 1's targets: network 2's classes over 0.5
    torch.testing.assert_close(hard, decoded[0]['output'].sigmoid() > 0.5)
    assert confident.all()  # CPS keeps every cell (no confidence threshold)


def test_supervised_losses_and_prediction_follow_semi_test_cfg(model) -> None:
    model.eval()
    data = model.data_preprocessor(make_batch(labeled=(True, False)), training=False)
    with torch.no_grad():
        first = model(**data, mode='tensor')
        samples = model(**copy.deepcopy(data), mode='predict')
        model.semi_test_cfg['predict_on'] = 'network_2'
        second = model(**data, mode='tensor')
        model.semi_test_cfg['predict_on'] = 'network_1'
        torch.testing.assert_close(first, model.network_1(**data, mode='tensor'))
        torch.testing.assert_close(second, model.network_2(**data, mode='tensor'))
        assert not torch.allclose(first, second)
        torch.testing.assert_close(samples[0].pred_bev_seg.probs, first[0].sigmoid())
        labeled = model.data_preprocessor(make_batch(labeled=(True, True)), training=True)
        losses = model(**labeled, mode='loss')
        assert set(losses) == {'sup_1_loss_dice', 'sup_2_loss_dice'}
        torch.testing.assert_close(losses['sup_2_loss_dice'], model.network_2(**labeled, mode='loss')['loss_dice'])
    with pytest.raises(ValueError, match='predict_on'):
        build(semi_test_cfg=dict(predict_on='teacher'))


def test_a_cps_checkpoint_reloads_and_a_single_network_one_is_refused(model, tmp_path) -> None:
    torch.save(dict(state_dict=model.state_dict()), tmp_path / 'cps.pth')
    reloaded = build(seed=3)
    load_checkpoint(reloaded, str(tmp_path / 'cps.pth'), strict=True)
    for key, value in model.state_dict().items():
        torch.testing.assert_close(reloaded.state_dict()[key], value)
    torch.save(dict(state_dict=model.network_1.state_dict()), tmp_path / 'sup.pth')
    with pytest.raises(ValueError, match='holds one network'):
        load_checkpoint(reloaded, str(tmp_path / 'sup.pth'))
