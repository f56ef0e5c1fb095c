"""Soft Dice over classes for multi-label BEV maps (the supervised loss of Semi-BEVseg)."""
from typing import Optional

import torch
from mmdet3d.registry import MODELS
from torch import nn


@MODELS.register_module()
class BEVDiceLoss(nn.Module):
    """``1 - mean_c 2 sum(p y) / (sum p + sum y + eps)``, sums over batch and cells of each class.

    Args:
        use_valid_mask: Only count valid cells (correct); ``False`` reproduces the reference, which
            ignores the visibility mask.
        eps: Smoothing term in the denominator.
        loss_weight: Multiplier of the loss.
        loss_name: Key of the loss in the loss dict.
    """

    def __init__(self,
                 use_valid_mask: bool = True,
                 eps: float = 1e-5,
                 loss_weight: float = 1.0,
                 loss_name: str = 'loss_dice') -> None:
        super().__init__()
        self.use_valid_mask = use_valid_mask
        self.eps = eps
        self.loss_weight = loss_weight
        self.loss_name = loss_name

    def forward(self, logits: torch.Tensor, labels: torch.Tensor, valid: Optional[torch.Tensor] = None) -> torch.Tensor:
        """Loss of a batch.

        Args:
            logits: ``B x C x Z x X``.
            labels: ``B x C x Z x X`` (bool or float in [0, 1]).
            valid: ``B x 1 x Z x X`` or ``B x Z x X`` validity; required when ``use_valid_mask``.

        Returns:
            Scalar loss.
        """
        probs = logits.sigmoid()
        labels = labels.to(probs.dtype)
        if self.use_valid_mask:
            if valid is None:
                raise ValueError('BEVDiceLoss(use_valid_mask=True) needs the validity mask')
            mask = valid.view(valid.shape[0], 1, *valid.shape[-2:]).to(probs.dtype)
            probs = probs * mask
            labels = labels * mask
        dims = (0, 2, 3)
        intersection = (probs * labels).sum(dims)
        dice = 2 * intersection / (probs.sum(dims) + labels.sum(dims) + self.eps)
        return self.loss_weight * (1 - dice.mean())
