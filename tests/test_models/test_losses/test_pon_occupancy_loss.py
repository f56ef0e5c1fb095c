"""PONOccupancyLoss: PON's training loss (OccupancyCriterion with its defaults.yml), written out by hand."""
import itertools
import math

import pytest
import torch

from projects.SemiBEVSeg.semibevseg.models.heads import DiceBEVHead
from projects.SemiBEVSeg.semibevseg.models.losses import PON_NUSCENES_CLASS_WEIGHTS, PONOccupancyLoss
from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASS_PRIORS

PRIORS = (0.4, 0.05, 0.01)


def batch(seed: int = 0):
    generator = torch.Generator().manual_seed(seed)
    logits = torch.randn(2, 3, 4, 5, generator=generator, dtype=torch.float64)
    labels = torch.rand(2, 3, 4, 5, generator=generator) > 0.6
    valid = torch.rand(2, 1, 4, 5, generator=generator) > 0.3
    return logits, labels, valid


def pon_by_hand(logits, labels, valid, priors, uncert_weight: float) -> float:
    """Element by element: positives weigh sqrt(1 / prior); invalid cells get BCE towards the prior."""
    total_xent = total_uncert = 0.0
    count = 0
    for b, c, z, x in itertools.product(*[range(n) for n in logits.shape]):
        p = 1 / (1 + math.exp(-logits[b, c, z, x].item()))
        count += 1
        if valid[b, 0, z, x]:
            y = float(labels[b, c, z, x])
            weight = math.sqrt(1 / priors[c]) if y else 1.0
            total_xent += -weight * (y * math.log(p) + (1 - y) * math.log(1 - p))
        else:
            prior = priors[c]
            total_uncert += -(prior * math.log(p) + (1 - prior) * math.log(1 - p))
    return total_xent / count + uncert_weight * total_uncert / count


def test_matches_pons_loss_written_out() -> None:
    logits, labels, valid = batch()
    loss = PONOccupancyLoss(class_priors=PRIORS)(logits, labels, valid)
    assert loss.item() == pytest.approx(pon_by_hand(logits, labels, valid, PRIORS, 0.001), rel=1e-6)
    without = PONOccupancyLoss(class_priors=PRIORS, uncert_weight=0.0)(logits, labels, valid)
    assert without.item() == pytest.approx(pon_by_hand(logits, labels, valid, PRIORS, 0.0), rel=1e-6)


def test_positive_weights_come_from_the_priors_not_from_the_config_list() -> None:
    loss = PONOccupancyLoss()  # PON's defaults: nuScenes priors, sqrt_inverse, 1.0 / 0.001
    expected = torch.tensor([math.sqrt(1 / p) for p in BEV_CLASS_PRIORS], dtype=torch.float32)
    torch.testing.assert_close(loss.positive_weights, expected)
    assert loss.positive_weights[0].item() == pytest.approx(1.496, abs=1e-3)  # drivable area
    assert loss.positive_weights[11].item() == pytest.approx(91.29, abs=1e-2)  # bicycle
    # PON's class_weights list (what ClassWeightedBCELoss uses) is another set of numbers.
    assert not torch.allclose(loss.positive_weights, torch.tensor(PON_NUSCENES_CLASS_WEIGHTS))
    assert (loss.xent_weight, loss.uncert_weight) == (1.0, 0.001)
    inverse = PONOccupancyLoss(class_priors=PRIORS, weight_mode='inverse')
    torch.testing.assert_close(inverse.positive_weights, torch.tensor([2.5, 20.0, 100.0]))


def test_invalid_cells_carry_no_label_loss_and_are_pulled_towards_the_prior() -> None:
    logits, labels, valid = batch(1)
    invalid = ~valid.expand_as(logits)
    loss = PONOccupancyLoss(class_priors=PRIORS)
    flipped = labels.clone()
    flipped[invalid] = ~flipped[invalid]
    assert loss(logits, flipped, valid).item() == pytest.approx(loss(logits, labels, valid).item(), rel=1e-12)
    # On invalid cells the minimum is at p = prior (gradient zero there), weighted 0.001 / N.
    at_prior = logits.clone()
    prior_logits = torch.logit(loss.class_priors.double()).view(1, -1, 1, 1).expand_as(logits)
    at_prior[invalid] = prior_logits[invalid]
    at_prior.requires_grad_(True)
    loss(at_prior, labels, valid).backward()
    assert at_prior.grad[invalid].abs().max().item() < 1e-15
    moved = at_prior.detach().clone()
    moved[invalid] += 1.0
    assert loss(moved, labels, valid) > loss(at_prior.detach(), labels, valid)


def test_means_run_over_all_cells() -> None:
    logits, labels, _ = batch(2)
    all_valid = torch.ones(2, 1, 4, 5, dtype=torch.bool)
    loss = PONOccupancyLoss(class_priors=PRIORS, uncert_weight=0.0)
    half = all_valid.clone()
    half[1] = False  # the second image invalid everywhere: its cells still count in N
    expected = loss(logits[:1], labels[:1], all_valid[:1]) / 2
    assert loss(logits, labels, half).item() == pytest.approx(expected.item(), rel=1e-12)


def test_bad_settings_are_refused_and_the_head_builds_it() -> None:
    with pytest.raises(ValueError, match='weight_mode'):
        PONOccupancyLoss(weight_mode='log')
    with pytest.raises(ValueError, match='probabilities'):
        PONOccupancyLoss(class_priors=[0.5, 1.0])
    with pytest.raises(ValueError, match='class priors'):
        PONOccupancyLoss()(*batch())  # 14 priors, 3 classes
    head = DiceBEVHead(in_channels=4, loss=dict(type='PONOccupancyLoss'))
    logits = torch.randn(1, 14, 3, 3, requires_grad=True)
    losses = head.loss(logits, torch.rand(1, 14, 3, 3) > 0.5, torch.ones(1, 1, 3, 3, dtype=torch.bool))
    assert set(losses) == {'loss_pon'} and losses['loss_pon'].requires_grad
