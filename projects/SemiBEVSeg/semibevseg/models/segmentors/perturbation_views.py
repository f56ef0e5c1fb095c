"""Perturbed views of an unlabeled batch: build a chain of perturbations, apply it, align BEV maps to it.

Shared by the semi-supervised segmentors that perturb their inputs (Mean Teacher's student view, Pi-Model,
UniMatch's strong views).
"""
from typing import Sequence, Tuple

import torch
from mmdet3d.registry import MODELS
from torch import nn

from ..perturbations import BasePerturbation


def build_perturbations(configs: Sequence[dict], owner: str) -> nn.ModuleList:
    """Build ``BasePerturbation`` configs, naming ``owner`` when one is of another kind."""
    perturbations = nn.ModuleList([MODELS.build(cfg) for cfg in configs])
    for perturbation in perturbations:
        if not isinstance(perturbation, BasePerturbation):
            raise TypeError(f'{owner} perturbations must be BasePerturbation subclasses, got '
                            f'{type(perturbation).__name__}')
    return perturbations


def perturb(perturbations: nn.ModuleList, imgs: torch.Tensor, cam2img: torch.Tensor,
            img_shape: Tuple[int, int]) -> Tuple[torch.Tensor, torch.Tensor]:
    """Apply ``perturbations`` in order to ``B x 3 x H x W`` images and their ``B x 3 x 3`` K (new tensors)."""
    for perturbation in perturbations:
        imgs, cam2img = perturbation(imgs, cam2img, img_shape)
    return imgs, cam2img


def with_perturbed_views(perturbations: nn.ModuleList, imgs: torch.Tensor, cam2img: torch.Tensor,
                         img_shape: Tuple[int, int], labeled: Sequence[int], unlabeled: Sequence[int],
                         num_views: int) -> Tuple[torch.Tensor, torch.Tensor]:
    """One forward's images for the Pi-Model and UniMatch: the batch labeled-first, then perturbed views.

    Args:
        perturbations: Applied (each view drawn anew) to the unlabeled images.
        imgs: ``B x 3 x H x W`` images of the mixed batch.
        cam2img: Their ``B x 3 x 3`` K.
        img_shape: ``(H, W)`` of the images.
        labeled: Batch indices of the ``L`` labeled samples.
        unlabeled: Batch indices of the ``U`` unlabeled samples.
        num_views: Perturbed copies of the unlabeled images (none when ``U = 0``).

    Returns:
        ``(L + U + num_views U) x 3 x H x W`` images (labeled, unlabeled in their own view, each perturbed
        view in turn) and their K.
    """
    order = list(labeled) + list(unlabeled)
    batch_imgs, batch_cam2img = [imgs[order]], [cam2img[order]]
    for _ in range(num_views if unlabeled else 0):
        view_imgs, view_cam2img = perturb(perturbations, imgs[unlabeled], cam2img[unlabeled], img_shape)
        batch_imgs.append(view_imgs)
        batch_cam2img.append(view_cam2img)
    return torch.cat(batch_imgs), torch.cat(batch_cam2img)


def align_to_view(perturbations: nn.ModuleList, bev: torch.Tensor) -> torch.Tensor:
    """Map a ``B x C x Z x X`` map of the unperturbed view into the perturbed view's BEV frame."""
    for perturbation in perturbations:
        bev = perturbation.align_to_student(bev)
    return bev
