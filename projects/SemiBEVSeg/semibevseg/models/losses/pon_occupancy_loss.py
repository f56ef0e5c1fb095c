"""PON's training loss as its code trains: prior-balanced BCE plus a prior-uncertainty term on invalid cells."""
from typing import Optional, Sequence, Union

import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS
from torch import nn

from ...structures import BEV_CLASS_PRIORS

WEIGHT_MODES = ('sqrt_inverse', 'inverse', 'equal')


@MODELS.register_module()
class PONOccupancyLoss(nn.Module):
    """The loss of PON's ``OccupancyCriterion`` with the settings of its ``configs/defaults.yml``.

    With class priors ``pi_c`` (positive rates), labels ``y``, logits ``x``, validity ``v`` (1 on
    visible cells) and ``N = B * C * Z * X``:

        w_c     = sqrt(1 / pi_c)                                  (weight_mode 'sqrt_inverse')
        L_bce   = 1/N sum v * (1 + (w_c - 1) y) * BCE(x, y)       positives w_c, negatives 1, invalid 0
        L_uncert = 1/N sum (1 - v) * BCE(x, pi_c)                 invalid cells pulled towards the prior
        L       = xent_weight * L_bce + uncert_weight * L_uncert  (PON: 1 and 0.001)

    Both means run over all ``N`` entries, invalid ones included (PON's ``F.binary_cross_entropy_with_logits``
    with a weight tensor and its ``(xent * invalid).mean()``), not over the valid or invalid count. This is
    PON's ``prior_uncertainty_loss``; the max-entropy ``uncertainty_loss`` of its older criterion is not what
    it trains with (``ClassWeightedBCELoss`` offers that one, with PON's unused ``class_weights`` list).

    Args:
        class_priors: ``pi_c`` per class, or ``'nuscenes'`` for PON's nuScenes priors.
        weight_mode: ``'sqrt_inverse'`` (PON's default), ``'inverse'`` (``1 / pi_c``) or ``'equal'`` (1).
        xent_weight: Weight of ``L_bce`` (PON: 1.0).
        uncert_weight: Weight of ``L_uncert`` (PON: 0.001; 0 disables it).
        loss_weight: Multiplier of the whole loss.
        loss_name: Key of the loss in the loss dict.
    """

    def __init__(self,
                 class_priors: Union[str, Sequence[float]] = 'nuscenes',
                 weight_mode: str = 'sqrt_inverse',
                 xent_weight: float = 1.0,
                 uncert_weight: float = 0.001,
                 loss_weight: float = 1.0,
                 loss_name: str = 'loss_pon') -> None:
        super().__init__()
        if isinstance(class_priors, str):
            if class_priors != 'nuscenes':
                raise ValueError(f"PONOccupancyLoss.class_priors: unknown name {class_priors!r}, expected 'nuscenes'")
            class_priors = BEV_CLASS_PRIORS
        priors = torch.tensor([float(p) for p in class_priors], dtype=torch.float32)
        if priors.numel() == 0 or not bool(((priors > 0) & (priors < 1)).all()):
            raise ValueError(f'PONOccupancyLoss.class_priors must be probabilities in (0, 1), got {priors.tolist()}')
        if weight_mode not in WEIGHT_MODES:
            raise ValueError(f'PONOccupancyLoss.weight_mode must be one of {WEIGHT_MODES}, got {weight_mode!r}')
        weights = {
            'sqrt_inverse': priors.reciprocal().sqrt(),
            'inverse': priors.reciprocal(),
            'equal': torch.ones_like(priors)
        }[weight_mode]
        self.register_buffer('class_priors', priors, persistent=False)
        self.register_buffer('positive_weights', weights, persistent=False)
        self.weight_mode = weight_mode
        self.xent_weight = xent_weight
        self.uncert_weight = uncert_weight
        self.loss_weight = loss_weight
        self.loss_name = loss_name

    def forward(self, logits: torch.Tensor, labels: torch.Tensor, valid: Optional[torch.Tensor] = None) -> torch.Tensor:
        """Loss of a batch.

        Args:
            logits: ``B x C x Z x X``.
            labels: ``B x C x Z x X`` bool or float.
            valid: ``B x 1 x Z x X`` or ``B x Z x X`` validity (all valid when ``None``: no uncertainty term).

        Returns:
            Scalar loss.
        """
        num_classes = self.class_priors.numel()
        if logits.shape[1] != num_classes:
            raise ValueError(f'PONOccupancyLoss has {num_classes} class priors but the logits have '
                             f'{logits.shape[1]} classes')
        labels = labels.to(logits.dtype)
        if valid is None:
            valid = torch.ones_like(logits[:, :1])
        valid = valid.view(valid.shape[0], 1, *valid.shape[-2:]).to(logits.dtype)  # B x 1 x Z x X
        positive_weights = self.positive_weights.to(logits).view(1, -1, 1, 1)
        cell_weights = valid * (1 + (positive_weights - 1) * labels)  # B x C x Z x X
        xent = (cell_weights * F.binary_cross_entropy_with_logits(logits, labels, reduction='none')).mean()
        loss = self.xent_weight * xent
        if self.uncert_weight > 0:
            priors = self.class_priors.to(logits).view(1, -1, 1, 1).expand_as(logits)
            towards_prior = F.binary_cross_entropy_with_logits(logits, priors, reduction='none')
            loss = loss + self.uncert_weight * ((1 - valid) * towards_prior).mean()
        return self.loss_weight * loss
