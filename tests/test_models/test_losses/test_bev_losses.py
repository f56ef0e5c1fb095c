"""Soft Dice and the class-weighted BCE against hand-written formulas."""
import math

import pytest
import torch
import torch.nn.functional as F

from projects.SemiBEVSeg.semibevseg.models.losses import BEVDiceLoss, ClassWeightedBCELoss


def batch(seed: int = 0):
    generator = torch.Generator().manual_seed(seed)
    logits = torch.randn(2, 3, 4, 5, generator=generator)
    labels = torch.rand(2, 3, 4, 5, generator=generator) > 0.6
    valid = torch.rand(2, 1, 4, 5, generator=generator) > 0.3
    return logits, labels, valid


def test_dice_is_one_minus_mean_class_dice_over_batch_and_valid_cells() -> None:
    logits, labels, valid = batch()
    p = logits.sigmoid()
    expected = 0.0
    for c in range(3):
        m = valid[:, 0]
        pc, yc = p[:, c][m], labels[:, c][m].float()
        expected += 2 * (pc * yc).sum() / (pc.sum() + yc.sum() + 1e-5)
    expected = 1 - expected / 3
    assert BEVDiceLoss()(logits, labels, valid).item() == pytest.approx(expected.item(), rel=1e-6)


def test_masked_dice_ignores_invalid_cells_and_unmasked_does_not() -> None:
    logits, labels, valid = batch()
    changed = logits.clone()
    changed[~valid.expand_as(logits)] += 5.0
    masked, unmasked = BEVDiceLoss(use_valid_mask=True), BEVDiceLoss(use_valid_mask=False)
    assert masked(changed, labels, valid).item() == pytest.approx(masked(logits, labels, valid).item(), rel=1e-6)
    assert abs(unmasked(changed, labels, valid).item() - unmasked(logits, labels, valid).item()) > 1e-3


def test_perfect_prediction_has_near_zero_dice_loss() -> None:
    _, labels, valid = batch()
    logits = torch.where(labels, 30.0, -30.0)
    assert BEVDiceLoss()(logits, labels, valid).item() < 1e-4


def test_class_weighted_bce_matches_the_weighted_bce_formula() -> None:
    logits, labels, valid = batch()
    weights = torch.tensor([2.0, 5.0, 1.5])
    w = ((weights.view(1, -1, 1, 1) - 1) * labels.float() + 1) * valid.float()
    expected = F.binary_cross_entropy_with_logits(logits, labels.float(), w)
    loss = ClassWeightedBCELoss(class_weights=weights.tolist())(logits, labels, valid)
    assert loss.item() == pytest.approx(expected.item(), rel=1e-6)


def test_uncertainty_term_is_zero_at_half_probability_on_invalid_cells() -> None:
    logits, labels, valid = batch()
    logits = torch.where(valid.expand_as(logits), logits, torch.zeros_like(logits))
    with_term = ClassWeightedBCELoss(class_weights=[1.0] * 3, uncertainty_weight=0.5)(logits, labels, valid)
    without = ClassWeightedBCELoss(class_weights=[1.0] * 3)(logits, labels, valid)
    assert with_term.item() == pytest.approx(without.item(), abs=1e-6)
    confident = torch.where(valid.expand_as(logits), logits, torch.full_like(logits, 8.0))
    extra = ClassWeightedBCELoss(class_weights=[1.0] * 3, uncertainty_weight=1.0)(confident, labels, valid)
    p = torch.sigmoid(torch.tensor(8.0))
    entropy_bits = -(p * p.log() + (1 - p) * (1 - p).log()) / math.log(2)
    base = ClassWeightedBCELoss(class_weights=[1.0] * 3)(confident, labels, valid)
    assert (extra - base).item() == pytest.approx(1 - entropy_bits.item(), rel=1e-4)


def test_class_weight_count_must_match_logits() -> None:
    logits, labels, valid = batch()
    with pytest.raises(ValueError, match='class weights'):
        ClassWeightedBCELoss(class_weights=[1.0] * 14)(logits, labels, valid)
