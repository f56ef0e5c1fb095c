"""BCE with fixed per-class positive weights (PON's unused config list), and an optional max-entropy term.

Not the loss PON trains with: that is :class:`PONOccupancyLoss`. This one differs in two places:

- the positive weights are a fixed list, by default the ``class_weights`` of PON's
  ``configs/datasets/nuscenes.yml`` (1.7 ... 44.3), which PON's ``OccupancyCriterion`` ignores (it derives
  ``sqrt(1 / prior)`` from the class priors instead: 1.5 ... 91.3);
- its optional term on invalid cells is the max-entropy loss ``1 - mean H(p) / ln 2`` of PON's older,
  commented-out criterion (``uncertainty_loss``), not the BCE towards the class prior that PON trains with
  (``prior_uncertainty_loss``); and it is off by default (PON: 0.001 of its own term).
The BCE term itself has PON's form (positives ``w_c``, negatives 1, invalid cells 0, mean over all cells).
"""
import math
from typing import Optional, Sequence

import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS
from torch import nn

# The class_weights list of PON's configs/datasets/nuscenes.yml (positives of class c weigh w_c, negatives 1).
PON_NUSCENES_CLASS_WEIGHTS = (1.7, 5.9, 3.3, 4.6, 8.0, 10.3, 10.6, 6.9, 11.8, 30.1, 33.6, 41.2, 44.3, 15.9)


@MODELS.register_module()
class ClassWeightedBCELoss(nn.Module):
    """Weighted BCE ``mean(w * BCE)`` with ``w = valid * (1 + (w_c - 1) y)``, averaged over all cells.

    Optionally adds the max-entropy loss ``1 - mean H(p) / ln 2`` over invalid cells, which drives
    predictions where nothing is known towards 0.5. See the module docstring for how this differs from
    PON's training loss (:class:`PONOccupancyLoss`).

    Args:
        class_weights: Positive-class weights ``w_c``, one per class (PON's unused nuScenes list by default).
        uncertainty_weight: Weight of the max-entropy term (0 disables it).
        loss_weight: Multiplier of the BCE term.
        loss_name: Key of the loss in the loss dict.
    """

    def __init__(self,
                 class_weights: Sequence[float] = PON_NUSCENES_CLASS_WEIGHTS,
                 uncertainty_weight: float = 0.0,
                 loss_weight: float = 1.0,
                 loss_name: str = 'loss_bce') -> None:
        super().__init__()
        self.register_buffer('class_weights', torch.tensor(class_weights, dtype=torch.float32), persistent=False)
        self.uncertainty_weight = uncertainty_weight
        self.loss_weight = loss_weight
        self.loss_name = loss_name

    def forward(self, logits: torch.Tensor, labels: torch.Tensor, valid: Optional[torch.Tensor] = None) -> torch.Tensor:
        """Loss of a batch.

        Args:
            logits: ``B x C x Z x X``.
            labels: ``B x C x Z x X`` bool or float.
            valid: ``B x 1 x Z x X`` or ``B x Z x X`` validity (all valid when ``None``).

        Returns:
            Scalar loss.
        """
        if logits.shape[1] != self.class_weights.numel():
            raise ValueError(f'ClassWeightedBCELoss has {self.class_weights.numel()} class weights but the '
                             f'logits have {logits.shape[1]} classes')
        labels = labels.to(logits.dtype)
        if valid is None:
            valid = torch.ones_like(logits[:, :1])
        mask = valid.view(valid.shape[0], 1, *valid.shape[-2:]).to(logits.dtype)
        weights = (1 + (self.class_weights.to(logits).view(1, -1, 1, 1) - 1) * labels) * mask
        loss = self.loss_weight * F.binary_cross_entropy_with_logits(logits, labels, weights)
        if self.uncertainty_weight > 0:
            invalid = (mask < 0.5).expand_as(logits)
            if invalid.any():
                selected = logits[invalid]
                # -H(p) = p log p + (1 - p) log(1 - p), written with logsigmoid for stability.
                negative_entropy = (
                    selected.sigmoid() * F.logsigmoid(selected) + (-selected).sigmoid() * F.logsigmoid(-selected))
                loss = loss + self.uncertainty_weight * (1 + negative_entropy.mean() / math.log(2))
        return loss
