"""BEVPseudoLabelLoss on hand-made tensors: what is thresholded, what is masked, what is detached."""
import math

import pytest
import torch

from projects.SemiBEVSeg.semibevseg.models.losses import BEVPseudoLabelLoss


def bce(logit: float, label: float) -> float:
    p = 1 / (1 + math.exp(-logit))
    return -(label * math.log(p) + (1 - label) * math.log(1 - p))


# One sample, two classes, one row of three cells; the target of cell 2 is positive for both classes
# (multi-label: thresholded per class, never an argmax over classes).
TARGET = torch.tensor([[[[0.9, 0.3, 0.7]], [[0.2, 0.55, 0.96]]]])
LOGITS = torch.tensor([[[[0.5, -1.0, 2.0]], [[1.5, 0.0, -0.5]]]])


def test_pseudo_labels_threshold_each_class_and_mark_confident_entries() -> None:
    loss = BEVPseudoLabelLoss(threshold=0.5, confidence_threshold=0.8)
    labels, confident = loss.pseudo_labels(TARGET)
    assert labels.tolist() == [[[[True, False, True]], [[False, True, True]]]]
    # max(q, 1 - q): 0.9 0.7 0.7 / 0.8 0.55 0.96 against tau = 0.8
    assert confident.tolist() == [[[[True, False, False]], [[True, False, True]]]]
    assert labels.dtype == torch.bool and confident.dtype == torch.bool
    # Another threshold moves the labels, not the confidence rule.
    labels, _ = BEVPseudoLabelLoss(threshold=0.8).pseudo_labels(TARGET)
    assert labels.tolist() == [[[[True, False, False]], [[False, False, True]]]]


def test_bce_averages_confident_entries_over_all_entries() -> None:
    loss = BEVPseudoLabelLoss(threshold=0.5, confidence_threshold=0.8, criterion='bce', loss_weight=2.0)
    kept = [(0, 0, 0.5, 1.0), (1, 0, 1.5, 0.0), (1, 2, -0.5, 1.0)]  # (class, cell, logit, pseudo-label)
    expected = 2.0 * sum(bce(logit, label) for _, _, logit, label in kept) / 6
    assert loss(LOGITS, TARGET).item() == pytest.approx(expected, rel=1e-6)


def test_a_confidence_threshold_up_to_one_half_keeps_every_entry() -> None:
    labels = (TARGET > 0.5).float()
    expected = sum(bce(logit, label) for logit, label in zip(LOGITS.flatten().tolist(), labels.flatten().tolist())) / 6
    for tau in (0.0, 0.5):
        assert BEVPseudoLabelLoss(confidence_threshold=tau)(LOGITS, TARGET).item() == pytest.approx(expected, rel=1e-6)


def test_weight_removes_cells_from_numerator_and_denominator() -> None:
    loss = BEVPseudoLabelLoss(threshold=0.5)
    weight = torch.tensor([[[[1.0, 0.0, 1.0]]]])  # B x 1 x Z x X: cell 1 is off the grid
    labels = (TARGET > 0.5).float()
    terms = [bce(LOGITS[0, c, 0, x].item(), labels[0, c, 0, x].item()) for c in range(2) for x in (0, 2)]
    assert loss(LOGITS, TARGET, weight).item() == pytest.approx(sum(terms) / 4, rel=1e-6)
    # A per-class weight (B x C x Z x X) works the same way.
    per_class = torch.zeros_like(TARGET)
    per_class[0, 1, 0, 2] = 1.0
    assert loss(LOGITS, TARGET, per_class).item() == pytest.approx(bce(-0.5, 1.0), rel=1e-6)
    assert loss(LOGITS, TARGET, torch.zeros_like(weight)).item() == 0.0


def test_dice_is_the_soft_dice_on_kept_entries() -> None:
    loss = BEVPseudoLabelLoss(threshold=0.5, confidence_threshold=0.8, criterion='dice', eps=0.0)
    p = LOGITS.sigmoid()[0, :, 0]
    # class 0 keeps cell 0 (label 1); class 1 keeps cells 0 (label 0) and 2 (label 1)
    dice_0 = 2 * p[0, 0] / (p[0, 0] + 1)
    dice_1 = 2 * p[1, 2] / (p[1, 0] + p[1, 2] + 1)
    assert loss(LOGITS, TARGET).item() == pytest.approx(1 - (dice_0 + dice_1).item() / 2, rel=1e-6)
    # Nothing kept: no signal, and no gradient.
    logits = LOGITS.clone().requires_grad_(True)
    empty = BEVPseudoLabelLoss(criterion='dice')(logits, TARGET, torch.zeros_like(TARGET[:, :1]))
    empty.backward()
    assert empty.item() == 0.0 and logits.grad.abs().sum() == 0


@pytest.mark.parametrize('criterion', ['bce', 'dice'])
def test_target_is_detached_and_only_kept_entries_receive_gradient(criterion: str) -> None:
    logits = LOGITS.clone().requires_grad_(True)
    target_logits = torch.logit(TARGET).requires_grad_(True)
    loss = BEVPseudoLabelLoss(threshold=0.5, confidence_threshold=0.8, criterion=criterion)
    loss(logits, target_logits.sigmoid()).backward()
    assert target_logits.grad is None
    confident = torch.tensor([[[[True, False, False]], [[True, False, True]]]])
    assert (logits.grad[~confident] == 0).all()
    assert (logits.grad[confident] != 0).all()
    # Pushing every logit towards its pseudo-label lowers the loss: the gradient has the right sign.
    labels = (TARGET > 0.5).float()
    assert ((logits.grad[confident] < 0) == (labels[confident] > 0)).all()


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match='threshold'):
        BEVPseudoLabelLoss(threshold=1.0)
    with pytest.raises(ValueError, match='confidence_threshold'):
        BEVPseudoLabelLoss(confidence_threshold=1.0)
    with pytest.raises(ValueError, match='criterion'):
        BEVPseudoLabelLoss(criterion='focal')
    with pytest.raises(ValueError, match=r'logits \(1, 2, 1, 3\) and target probabilities \(1, 1, 1, 3\)'):
        BEVPseudoLabelLoss()(LOGITS, TARGET[:, :1])
