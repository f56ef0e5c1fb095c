"""The interface of a consistency perturbation: the student's view of an unlabeled batch."""
from abc import ABCMeta, abstractmethod
from typing import Tuple

import torch
from torch import nn


class BasePerturbation(nn.Module, metaclass=ABCMeta):
    """Turns the teacher's view of an unlabeled batch into the student's view.

    A perturbation returns new tensors (never edits its inputs: the teacher keeps its own images and K)
    and says how BEV outputs computed in the teacher's view map into the student's view, so the
    consistency losses compare like with like.
    """

    @abstractmethod
    def forward(self, imgs: torch.Tensor, cam2img: torch.Tensor,
                img_shape: Tuple[int, int]) -> Tuple[torch.Tensor, torch.Tensor]:
        """The student's inputs.

        Args:
            imgs: ``B x 3 x H x W`` normalised images (the teacher's view).
            cam2img: ``B x 3 x 3`` intrinsics of ``imgs``.
            img_shape: ``(H, W)`` of the network input.

        Returns:
            ``(imgs, cam2img)`` of the student's view, new tensors of the same shapes.
        """

    def align_to_student(self, bev: torch.Tensor) -> torch.Tensor:
        """Map a ``B x C x Z x X`` BEV map of the teacher's view into the student's view (default: same)."""
        return bev
