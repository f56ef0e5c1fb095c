"""How hard each loss term pulls on the trained network: the gradient norm of every term of a training batch.

A semi-supervised method acts through the gradient of its unlabeled terms, not through their logged value: a
consistency loss of 1e-4 may still move the weights if its gradient is not small against the supervised one.
"""
from typing import Dict, List, Sequence

import torch
from torch import nn

from ..models.segmentors import BEVSegmentor

SUPERVISED_PREFIX = 'sup_'
SUPERVISED_TOTAL = 'supervised (sum of sup_*)'
UNLABELED_TOTAL = 'unlabeled (sum of the other terms)'


def trained_parameters(model: nn.Module) -> List[nn.Parameter]:
    """The parameters the optimiser steps: a Mean Teacher's student (its teacher follows by EMA), else all."""
    network = getattr(model, 'student', model)
    return [parameter for parameter in network.parameters() if parameter.requires_grad]


def _gradient_norm(value: torch.Tensor, parameters: Sequence[nn.Parameter]) -> float:
    gradients = torch.autograd.grad(value, parameters, retain_graph=True, allow_unused=True)
    squares = [gradient.float().pow(2).sum() for gradient in gradients if gradient is not None]
    return float(torch.stack(squares).sum().sqrt()) if squares else 0.0


def loss_gradient_norms(model: nn.Module, batch: dict) -> Dict[str, Dict[str, float]]:
    """Each loss term of one training batch: its value and the L2 norm of its gradient.

    The model's own ``data_preprocessor`` and ``loss`` run as in ``train_step`` (no optimiser step). Terms
    named ``sup_*`` are the supervised ones; every other ``loss*`` term counts as unlabeled (consistency,
    pseudo-label); a plain ``BEVSegmentor``'s terms are all supervised. Their sums get an entry each, so
    that ``ratio_to_supervised`` of the unlabeled sum says how much the unlabeled images steer the update
    against the labeled ones.

    Args:
        model: A ``BEVSegmentor`` or a semi-supervised segmentor, in training mode.
        batch: One batch of the training dataloader (``dict(inputs=..., data_samples=...)``).

    Returns:
        ``{term: dict(value=..., grad_norm=..., ratio_to_supervised=...)}``; the ratio is the term's gradient
        norm over the supervised sum's (absent when the batch has no supervised term).
    """
    parameters = trained_parameters(model)
    data = model.data_preprocessor(batch, training=True)
    losses = model(**data, mode='loss')
    terms = {}
    for name, value in losses.items():
        if 'loss' not in name:
            continue
        terms[name] = sum(value) if isinstance(value, (list, tuple)) else value
    supervised_only = type(model) is BEVSegmentor  # its terms carry no prefix: all of them are supervised
    supervised = [value for name, value in terms.items() if supervised_only or name.startswith(SUPERVISED_PREFIX)]
    unlabeled = [] if supervised_only else [
        value for name, value in terms.items() if not name.startswith(SUPERVISED_PREFIX)
    ]
    if supervised:
        terms[SUPERVISED_TOTAL] = torch.stack(supervised).sum()
    if unlabeled:
        terms[UNLABELED_TOTAL] = torch.stack(unlabeled).sum()
    result = {
        name: dict(value=float(value.detach()), grad_norm=_gradient_norm(value, parameters))
        for name, value in terms.items()
    }
    if SUPERVISED_TOTAL in result:
        reference = result[SUPERVISED_TOTAL]['grad_norm']
        for entry in result.values():
            entry['ratio_to_supervised'] = entry['grad_norm'] / reference if reference > 0 else float('inf')
    return result


def mean_over_batches(per_batch: Sequence[Dict[str, Dict[str, float]]]) -> Dict[str, Dict[str, float]]:
    """Mean of every field of :func:`loss_gradient_norms` over batches (terms missing from a batch skipped)."""
    names = list(dict.fromkeys(name for batch in per_batch for name in batch))
    means = {}
    for name in names:
        entries = [batch[name] for batch in per_batch if name in batch]
        fields = list(dict.fromkeys(field for entry in entries for field in entry))
        means[name] = {
            field: sum(entry[field] for entry in entries if field in entry) / sum(field in entry for entry in entries)
            for field in fields
        }
        means[name]['batches'] = len(entries)
    return means
