"""Loss against hard multi-label pseudo-labels: per-class sigmoid threshold, optional confidence mask."""
from typing import Optional, Tuple

import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS
from torch import nn

_CRITERIA = ('bce', 'dice')


@MODELS.register_module()
class BEVPseudoLabelLoss(nn.Module):
    """Train logits on another prediction's thresholded probabilities (CPS, UniMatch on BEV maps).

    From the target probabilities ``q`` (``B x C x Z x X``, taken detached: the prediction that makes the
    labels receives no gradient from this loss) each class of each cell gets

    - a hard pseudo-label ``y = q > threshold`` (multi-label: classes are thresholded independently,
      never an argmax over classes);
    - a confidence mask ``m = max(q, 1 - q) >= confidence_threshold`` (UniMatch's ignore rule per class;
      since ``max(q, 1 - q) >= 0.5`` always, any ``confidence_threshold <= 0.5`` keeps every cell, as CPS does).

    An optional ``weight`` (``B x 1 x Z x X`` or ``B x C x Z x X``, e.g. the on-grid mask of a BEV-space
    augmentation) multiplies the mask. The criterion is then

    - ``'bce'``: ``sum(m w BCE(logits, y)) / sum(w)`` over classes and cells: like UniMatch, unconfident
      entries stay in the denominator, so the loss shrinks when few entries are confident;
    - ``'dice'``: ``1 - mean_c 2 sum(p y m w) / (sum(p m w) + sum(y m w) + eps)`` with ``p = sigmoid(logits)``,
      sums over batch and cells of each class (the supervised Dice restricted to the kept entries).

    Args:
        threshold: Probability above which a class is a positive pseudo-label.
        confidence_threshold: ``tau`` of the confidence mask, in [0, 1); 0 keeps every entry.
        criterion: ``'bce'`` or ``'dice'``.
        eps: Smoothing term of the Dice denominator.
        loss_weight: Multiplier of the loss (the consistency weight of the method).
        loss_name: Key of the loss in the loss dict.
    """

    def __init__(self,
                 threshold: float = 0.5,
                 confidence_threshold: float = 0.0,
                 criterion: str = 'bce',
                 eps: float = 1e-5,
                 loss_weight: float = 1.0,
                 loss_name: str = 'loss_pseudo_label') -> None:
        super().__init__()
        if not 0.0 < threshold < 1.0:
            raise ValueError(f'BEVPseudoLabelLoss.threshold must lie in (0, 1), got {threshold}')
        if not 0.0 <= confidence_threshold < 1.0:
            raise ValueError(f'BEVPseudoLabelLoss.confidence_threshold must lie in [0, 1), got {confidence_threshold}')
        if criterion not in _CRITERIA:
            raise ValueError(f'BEVPseudoLabelLoss.criterion must be one of {_CRITERIA}, got {criterion!r}')
        self.threshold = threshold
        self.confidence_threshold = confidence_threshold
        self.criterion = criterion
        self.eps = eps
        self.loss_weight = loss_weight
        self.loss_name = loss_name

    @torch.no_grad()
    def pseudo_labels(self, target_probs: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        """Hard labels and confidence mask of ``B x C x Z x X`` probabilities, both bool and graph-free."""
        target_probs = target_probs.detach()
        labels = target_probs > self.threshold
        confident = torch.maximum(target_probs, 1 - target_probs) >= self.confidence_threshold
        return labels, confident

    def forward(self,
                logits: torch.Tensor,
                target_probs: torch.Tensor,
                weight: Optional[torch.Tensor] = None) -> torch.Tensor:
        """Loss of a batch.

        Args:
            logits: ``B x C x Z x X`` logits of the network being trained.
            target_probs: ``B x C x Z x X`` probabilities in [0, 1] the pseudo-labels come from.
            weight: Optional ``B x 1 x Z x X`` or ``B x C x Z x X`` non-negative weight of each entry.

        Returns:
            Scalar loss (0 with a zero gradient when no entry has weight).
        """
        if logits.shape != target_probs.shape:
            raise ValueError(f'BEVPseudoLabelLoss: logits {tuple(logits.shape)} and target probabilities '
                             f'{tuple(target_probs.shape)} differ')
        labels, confident = self.pseudo_labels(target_probs)
        labels = labels.to(logits.dtype)
        weight = torch.ones_like(logits[:, :1]) if weight is None else weight.to(logits.dtype)
        weight = weight.expand_as(logits)
        kept = confident.to(logits.dtype) * weight
        if self.criterion == 'bce':
            bce = F.binary_cross_entropy_with_logits(logits, labels, reduction='none')
            loss = (bce * kept).sum() / weight.sum().clamp(min=1.0)
        else:
            probs = logits.sigmoid()
            dims = (0, 2, 3)
            intersection = (probs * labels * kept).sum(dims)
            denominator = (probs * kept).sum(dims) + (labels * kept).sum(dims) + self.eps
            loss = 1 - (2 * intersection / denominator).mean()
            # A Dice with nothing kept is 1 - 0 = 1 but carries no information: report it as 0.
            loss = loss * (kept.sum() > 0).to(loss.dtype)
        return self.loss_weight * loss
