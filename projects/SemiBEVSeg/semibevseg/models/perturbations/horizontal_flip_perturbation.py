"""Horizontal image flip with the matching intrinsics: the perturbation of the paper's consistency losses."""
from typing import Tuple

import torch
from mmdet3d.registry import MODELS

from ...structures import flip_bev, flip_intrinsics
from .base_perturbation import BasePerturbation


@MODELS.register_module()
class HorizontalFlipPerturbation(BasePerturbation):
    """Student sees ``u -> W - u`` with ``cx' = W - cx``; teacher BEV maps are mirrored ``x -> -x``.

    The mirror image of a scene seen with the mirrored K is the mirror scene, so the student's BEV
    output should equal the teacher's flipped about the optical axis (an exact column reversal on the
    project's cell-centred grid).
    """

    def forward(self, imgs: torch.Tensor, cam2img: torch.Tensor,
                img_shape: Tuple[int, int]) -> Tuple[torch.Tensor, torch.Tensor]:
        """Flip ``B x 3 x H x W`` images and their ``B x 3 x 3`` K (a copy: the teacher keeps its K)."""
        width = imgs.shape[-1]
        if int(img_shape[1]) != width:
            raise ValueError(f'HorizontalFlipPerturbation: the batch is padded to width {width} but the images '
                             f'are {img_shape[1]} wide; use pad_size_divisor=1 so that flipping the batch '
                             'flips each image')
        return torch.flip(imgs, dims=(-1, )), flip_intrinsics(cam2img, width)

    def align_to_student(self, bev: torch.Tensor) -> torch.Tensor:
        """Mirror ``B x C x Z x X`` about the camera's optical axis."""
        return flip_bev(bev)
