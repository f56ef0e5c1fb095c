"""How hard each loss term pulls on the trained network: the gradient norm of every term of a training batch.

A semi-supervised method acts through the gradient of its unlabeled terms, not through their logged value: a
consistency loss of 1e-4 may still move the weights if its gradient is not small against the supervised one.
"""
import copy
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


def _split_terms(model: nn.Module, losses: Dict[str, torch.Tensor]) -> Dict[str, List[torch.Tensor]]:
    """The loss terms of ``losses`` as ``{'terms': {name: value}, 'supervised': [...], 'unlabeled': [...]}``."""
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
    return dict(terms=terms, supervised=supervised, unlabeled=unlabeled)


def _gradient_norm(value: torch.Tensor, parameters: Sequence[nn.Parameter]) -> float:
    return float(_gradients(value, parameters).norm())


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
    split = _split_terms(model, model(**data, mode='loss'))
    terms, supervised, unlabeled = split['terms'], split['supervised'], split['unlabeled']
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


def _gradients(value: torch.Tensor, parameters: Sequence[nn.Parameter]) -> torch.Tensor:
    """The float32 gradient of ``value`` with respect to ``parameters``, flattened (unused ones as zeros)."""
    gradients = torch.autograd.grad(value, parameters, retain_graph=True, allow_unused=True)
    return torch.cat([(torch.zeros_like(p) if g is None else g).float().flatten()
                      for g, p in zip(gradients, parameters)])


def unlabeled_gradient_under_autocast(model: nn.Module, batch: dict, dtype: torch.dtype) -> Dict[str, float]:
    """How much of the unlabeled terms' gradient survives a training backward pass under ``dtype`` autocast.

    Training back-propagates the sum of the supervised and the unlabeled terms in one pass; under bfloat16
    autocast every convolution's weight gradient is formed over the whole batch (labeled and unlabeled images)
    and rounded to bfloat16 (8-bit mantissa, a relative step of 2^-8), so an unlabeled contribution far
    below the supervised gradient is largely rounded away. The contribution the optimiser receives is
    ``grad(sup + unlabeled) - grad(sup)``, both through the same autocast graph; its reference is
    ``grad(unlabeled)`` in float32 (autocast off). The device is the model's parameters'.

    Args:
        model: A semi-supervised segmentor in training mode.
        batch: One training batch with labeled and unlabeled images.
        dtype: The autocast dtype (``torch.bfloat16``; ``torch.float16`` on CUDA).

    Returns:
        ``ratio_to_supervised`` (float32 unlabeled over supervised gradient norm), ``relative_error`` (norm of
        the autocast contribution's error over the reference's norm; 0: all of it arrives, 1: as large as
        the signal) and ``cosine`` (direction agreement of the two).

    Raises:
        ValueError: the batch has no supervised or no unlabeled term.
    """
    parameters = trained_parameters(model)
    device_type = parameters[0].device.type

    def terms(enabled: bool) -> Dict[str, List[torch.Tensor]]:
        with torch.autocast(device_type, dtype=dtype, enabled=enabled):
            split = _split_terms(model,
                                 model(**model.data_preprocessor(copy.deepcopy(batch), training=True), mode='loss'))
        if not split['supervised'] or not split['unlabeled']:
            raise ValueError('unlabeled_gradient_under_autocast needs a batch with labeled and unlabeled images '
                             f'(terms: {", ".join(split["terms"]) or "none"})')
        return split

    reference = terms(enabled=False)
    unlabeled_reference = _gradients(torch.stack(reference['unlabeled']).sum(), parameters)
    supervised_reference = _gradients(torch.stack(reference['supervised']).sum(), parameters)
    cast = terms(enabled=True)
    supervised = torch.stack(cast['supervised']).sum()
    arrived = _gradients(supervised + torch.stack(cast['unlabeled']).sum(), parameters) - _gradients(
        supervised, parameters)
    reference_norm = unlabeled_reference.norm()
    return dict(
        ratio_to_supervised=float(reference_norm / supervised_reference.norm()),
        relative_error=float((arrived - unlabeled_reference).norm() / reference_norm),
        cosine=float(torch.nn.functional.cosine_similarity(arrived, unlabeled_reference, dim=0)))
