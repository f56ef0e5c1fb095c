"""DiceBEVHead: prior initialisation, loss dict and thresholded multi-label prediction."""
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.models.heads import DiceBEVHead
from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASS_PRIORS


def test_nuscenes_prior_init_predicts_the_priors_everywhere() -> None:
    head = DiceBEVHead(in_channels=8, class_priors='nuscenes')
    head.init_weights()
    probs, labels = head.predict(head(torch.randn(2, 8, 6, 7)))
    assert probs.shape == (2, 14, 6, 7)
    torch.testing.assert_close(probs[0, :, 3, 4], torch.tensor(BEV_CLASS_PRIORS), rtol=1e-5, atol=1e-7)
    assert not labels.any()


def test_single_prior_and_bad_priors() -> None:
    head = DiceBEVHead(in_channels=4, class_priors=0.01)
    head.init_weights()
    assert torch.allclose(head(torch.randn(1, 4, 2, 2)).sigmoid(), torch.tensor(0.01))
    with pytest.raises(ValueError, match='class_priors'):
        DiceBEVHead(in_channels=4, class_priors=[0.5] * 3)
    with pytest.raises(ValueError, match='unknown name'):
        DiceBEVHead(in_channels=4, class_priors='argoverse')


def test_predict_is_multi_label_sigmoid_threshold() -> None:
    logits = torch.tensor([2.0, -1.0, 0.1, -0.1]).view(1, 4, 1, 1)
    probs, labels = DiceBEVHead.predict(logits, threshold=0.5)
    assert labels.view(-1).tolist() == [True, False, True, False]  # several classes per cell allowed
    _, strict = DiceBEVHead.predict(logits, threshold=0.8)
    assert strict.view(-1).tolist() == [True, False, False, False]


def test_loss_key_follows_the_loss_and_shapes_are_checked() -> None:
    labels = torch.rand(2, 14, 4, 4) > 0.5
    valid = torch.ones(2, 1, 4, 4, dtype=torch.bool)
    dice = DiceBEVHead(in_channels=4)
    bce = DiceBEVHead(in_channels=4, loss=dict(type='ClassWeightedBCELoss'))
    logits = torch.randn(2, 14, 4, 4, requires_grad=True)
    assert set(dice.loss(logits, labels, valid)) == {'loss_dice'}
    assert set(bce.loss(logits, labels, valid)) == {'loss_bce'}
    with pytest.raises(ValueError, match='gt_bev_seg.label'):
        dice.loss(logits, labels[:, :, :3], valid)


def test_several_losses_are_summed_terms_of_the_loss_dict() -> None:
    head = DiceBEVHead(in_channels=4, loss=[dict(type='BEVDiceLoss'), dict(type='ClassWeightedBCELoss')])
    labels = torch.rand(2, 14, 4, 4) > 0.5
    valid = torch.ones(2, 1, 4, 4, dtype=torch.bool)
    logits = torch.randn(2, 14, 4, 4)
    losses = head.loss(logits, labels, valid)
    assert set(losses) == {'loss_dice', 'loss_bce'}
    assert losses['loss_dice'] == DiceBEVHead(in_channels=4).loss(logits, labels, valid)['loss_dice']
    with pytest.raises(ValueError, match='distinct loss_name'):
        DiceBEVHead(in_channels=4, loss=[dict(type='BEVDiceLoss'), dict(type='BEVDiceLoss')])


def test_dice_alone_rewards_uniform_confidence_and_bce_does_not() -> None:
    # Why the CPU config adds BCE: for a network that cannot yet localise (uniform p), Dice keeps
    # improving as p -> 1 while BCE has its optimum at the positive rate.
    labels = torch.zeros(1, 14, 10, 10, dtype=torch.bool)
    labels[:, :, :2] = True  # 20 % positives
    valid = torch.ones(1, 1, 10, 10, dtype=torch.bool)
    dice = DiceBEVHead(in_channels=4).loss_modules[0]
    bce = DiceBEVHead(in_channels=4, loss=dict(type='ClassWeightedBCELoss', class_weights=[1.0] * 14)).loss_modules[0]
    uniform = [torch.full((1, 14, 10, 10), torch.logit(torch.tensor(q)).item()) for q in (0.2, 0.6, 0.99)]
    dice_values = [dice(x, labels, valid).item() for x in uniform]
    bce_values = [bce(x, labels, valid).item() for x in uniform]
    assert dice_values[0] > dice_values[1] > dice_values[2]
    assert bce_values[0] < bce_values[1] < bce_values[2]
