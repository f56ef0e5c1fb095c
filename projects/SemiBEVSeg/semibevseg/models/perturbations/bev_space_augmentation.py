"""BEVDet-style augmentation in BEV space: rotate / flip the BEV feature and its target together."""
import math
from typing import Tuple

import torch
from mmdet3d.registry import MODELS
from torch import nn

from ...structures import BEVGrid, bev_rotation_matrix, warp_bev_maps


@MODELS.register_module()
class BEVSpaceAugmentation(nn.Module):
    """Random rotation about the camera origin and mirror ``x -> -x`` of BEV maps, one draw per sample.

    Unlike conjoint rotation, the image is untouched: the view transformer's output is transformed
    before the decoder and the target (label, validity, or the teacher's outputs) with it, which asks
    the decoder to be equivariant (BEVDet's BEV data augmentation). A draw is a 2 x 2 orthogonal matrix
    ``A`` taking ``(x, z)`` of the original frame to the augmented one; each output cell samples the
    input at ``A^T`` of its centre, so cells that come from outside the grid are flagged by the returned
    ``inside`` mask (their values are zero).

    Args:
        rotate_range: Largest rotation in degrees; 0 disables rotation.
        rotate_prob: Probability of rotating a sample.
        flip_prob: Probability of mirroring a sample.
        bev_grid: Extents of the BEV grid (:class:`BEVGrid` keywords); any resolution of them works.
    """

    def __init__(self,
                 rotate_range: float = 0.0,
                 rotate_prob: float = 0.5,
                 flip_prob: float = 0.0,
                 bev_grid: dict = dict()) -> None:
        super().__init__()
        for name, value in (('rotate_prob', rotate_prob), ('flip_prob', flip_prob)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f'BEVSpaceAugmentation.{name} must lie in [0, 1], got {value}')
        if not 0.0 <= rotate_range <= 180.0:
            raise ValueError(f'BEVSpaceAugmentation.rotate_range must lie in [0, 180] degrees, got {rotate_range}')
        self.rotate_range = rotate_range
        self.rotate_prob = rotate_prob if rotate_range > 0 else 0.0
        self.flip_prob = flip_prob
        self.bev_grid = BEVGrid(**bev_grid)

    def sample(self, batch_size: int, device: torch.device) -> torch.Tensor:
        """``B x 2 x 2`` matrices ``A = F R`` (rotation as :func:`yaw_rotation`'s x-z block, then mirror)."""
        rotate = torch.rand(batch_size, device=device) < self.rotate_prob
        angle = (2 * torch.rand(batch_size, device=device) - 1) * math.radians(self.rotate_range) * rotate
        matrices = bev_rotation_matrix(angle)
        flip = torch.rand(batch_size, device=device) < self.flip_prob
        mirror = torch.ones(batch_size, 2, device=device)
        mirror[:, 0] = torch.where(flip, -1.0, 1.0)
        return mirror[:, :, None] * matrices

    def warp(self,
             bev: torch.Tensor,
             matrices: torch.Tensor,
             mode: str = 'bilinear') -> Tuple[torch.Tensor, torch.Tensor]:
        """Resample ``B x C x Z x X`` maps into the augmented frame.

        Args:
            bev: Maps on a grid with :attr:`bev_grid`'s extents (e.g. 98 x 100 features, 196 x 200 labels).
            matrices: ``B x 2 x 2`` from :meth:`sample`.
            mode: ``'bilinear'`` for features and probabilities, ``'nearest'`` for labels.

        Returns:
            ``(warped, inside)``: ``B x C x Z x X`` and the ``B x 1 x Z x X`` bool mask of cells whose
            source lies on the grid.
        """
        return warp_bev_maps(bev, matrices, self.bev_grid, mode)

    def warp_labels(self, labels: torch.Tensor, valid: torch.Tensor,
                    matrices: torch.Tensor) -> Tuple[torch.Tensor, torch.Tensor]:
        """Nearest-resample ``B x C x Z x X`` bool labels and ``B x 1 x Z x X`` validity (outside: invalid)."""
        warped, inside = self.warp(torch.cat([labels, valid], 1).float(), matrices, mode='nearest')
        warped = warped > 0.5
        return warped[:, :-1] & inside, warped[:, -1:] & inside
