"""The one interface every view transformer implements, so PON's and BEVFormer's swap by config."""
from abc import ABCMeta, abstractmethod
from typing import Sequence, Tuple

import torch
from mmengine.model import BaseModule

from ...structures import BEVGrid


class BaseViewTransformer(BaseModule, metaclass=ABCMeta):
    """Image features + intrinsics + image size -> BEV feature on the view-transformer grid.

    Args:
        bev_grid: Label grid (dict or :class:`BEVGrid`), e.g. 0.25 m cells, 196 x 200.
        feature_resolution: Cell size of the output feature grid in metres (0.5 -> 98 x 100).
        out_channels: Channels of the BEV feature (64 for PON and the consistency loss L_fc).
        init_cfg: mmengine initialisation config.
    """

    def __init__(self,
                 bev_grid: dict = dict(),
                 feature_resolution: float = 0.5,
                 out_channels: int = 64,
                 init_cfg: dict = None) -> None:
        super().__init__(init_cfg=init_cfg)
        grid = bev_grid if isinstance(bev_grid, BEVGrid) else BEVGrid(**bev_grid)
        self.bev_grid = grid
        self.feature_grid = grid.with_resolution(feature_resolution)
        self.out_channels = out_channels

    @property
    def feature_shape(self) -> Tuple[int, int]:
        """``(Z, X)`` of the output feature (98 x 100 by default)."""
        return self.feature_grid.shape

    @abstractmethod
    def forward(self, features: Sequence[torch.Tensor], cam2img: torch.Tensor, img_shape: Tuple[int,
                                                                                                int]) -> torch.Tensor:
        """Lift multi-scale image features into the BEV plane.

        Args:
            features: FPN levels, finest first, each ``B x C x H_l x W_l``. A level of stride ``s`` has
                ``ceil(H / s) x ceil(W / s)`` cells (more with batch padding) and its column ``j`` (row
                ``i``) is computed at input pixel ``u = s * j + 0.5`` (``v = s * i + 0.5``), the first
                pixel of each stride, as same-padded strided convolutions and max-pools place it; see
                :func:`~semibevseg.structures.pixel_to_feature`. Implementations sample there, so that
                under a horizontal image flip a cell and its mirror read the same scene point.
            cam2img: ``B x 3 x 3`` intrinsics of the network input (after resize, flip, rotation).
            img_shape: ``(H, W)`` of the network input in pixels (before batch padding).

        Returns:
            ``B x out_channels x Z x X`` BEV feature on :attr:`feature_grid`.
        """
