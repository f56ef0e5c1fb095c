"""The one BEV grid convention shared by labels, view transformers, flips and rotations."""
from dataclasses import dataclass
from typing import Tuple

import numpy as np
import torch


@dataclass(frozen=True)
class BEVGrid:
    """A metric grid on the camera's x-z plane (camera frame: x right, y down, z forward).

    Rows index depth z (row 0 nearest the camera), columns index lateral x (column 0 leftmost).
    Cell ``(i, j)`` covers ``[x_min + j*res, x_min + (j+1)*res] x [z_min + i*res, z_min + (i+1)*res]``
    and its *centre* is the point every consumer samples, renders or rotates. With centres at the middle
    of cells the horizontal flip ``j -> num_cols - 1 - j`` is the exact mirror ``x -> -x``.

    Args:
        x_min: Left edge in metres.
        x_max: Right edge in metres.
        z_min: Near edge in metres.
        z_max: Far edge in metres.
        resolution: Cell size in metres.
    """

    x_min: float = -25.0
    x_max: float = 25.0
    z_min: float = 1.0
    z_max: float = 50.0
    resolution: float = 0.25

    def __post_init__(self) -> None:
        if self.resolution <= 0:
            raise ValueError(f'BEVGrid.resolution must be positive, got {self.resolution}')
        for name, low, high in (('x', self.x_min, self.x_max), ('z', self.z_min, self.z_max)):
            cells = (high - low) / self.resolution
            if high <= low or abs(cells - round(cells)) > 1e-6:
                raise ValueError(f'BEVGrid {name} extent [{low}, {high}] must be increasing and a whole number '
                                 f'of {self.resolution} m cells')

    @property
    def num_rows(self) -> int:
        """Number of depth rows (196 for the default grid)."""
        return int(round((self.z_max - self.z_min) / self.resolution))

    @property
    def num_cols(self) -> int:
        """Number of lateral columns (200 for the default grid)."""
        return int(round((self.x_max - self.x_min) / self.resolution))

    @property
    def shape(self) -> Tuple[int, int]:
        """``(num_rows, num_cols)``, i.e. ``Z x X``."""
        return self.num_rows, self.num_cols

    def with_resolution(self, resolution: float) -> 'BEVGrid':
        """The same area at another cell size (e.g. the 0.5 m view-transformer feature grid)."""
        return BEVGrid(self.x_min, self.x_max, self.z_min, self.z_max, resolution)

    def x_centres(self) -> np.ndarray:
        """Lateral coordinate of each column's centre, shape ``X``."""
        return self.x_min + (np.arange(self.num_cols) + 0.5) * self.resolution

    def z_centres(self) -> np.ndarray:
        """Depth coordinate of each row's centre, shape ``Z``."""
        return self.z_min + (np.arange(self.num_rows) + 0.5) * self.resolution

    def cell_centres(self) -> Tuple[np.ndarray, np.ndarray]:
        """Metric centres of all cells as two ``Z x X`` arrays ``(x, z)``."""
        z, x = np.meshgrid(self.z_centres(), self.x_centres(), indexing='ij')
        return x, z

    def cell_centres_tensor(self,
                            device: torch.device = torch.device('cpu'),
                            dtype: torch.dtype = torch.float32) -> Tuple[torch.Tensor, torch.Tensor]:
        """:meth:`cell_centres` as tensors, each ``Z x X``."""
        x, z = self.cell_centres()
        return (torch.as_tensor(x, device=device, dtype=dtype), torch.as_tensor(z, device=device, dtype=dtype))

    def metric_to_cell(self, x: np.ndarray, z: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Continuous cell coordinates ``(col, row)`` of metric points; a centre maps to ``j + 0.5``."""
        return (np.asarray(x) - self.x_min) / self.resolution, (np.asarray(z) - self.z_min) / self.resolution

    def cell_to_metric(self, col: np.ndarray, row: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Inverse of :meth:`metric_to_cell`."""
        return self.x_min + np.asarray(col) * self.resolution, self.z_min + np.asarray(row) * self.resolution

    def bev_to_camera_affine(self) -> np.ndarray:
        """3 x 3 affine mapping homogeneous cell coordinates ``(col, row, 1)`` to camera ``(x, z, 1)``."""
        return np.array([[self.resolution, 0.0, self.x_min], [0.0, self.resolution, self.z_min], [0.0, 0.0, 1.0]])

    def to_dict(self) -> dict:
        """Plain-data form for info files and configs."""
        return dict(x_min=self.x_min, x_max=self.x_max, z_min=self.z_min, z_max=self.z_max, resolution=self.resolution)


def flip_bev(bev: torch.Tensor) -> torch.Tensor:
    """Mirror a BEV map or feature about the camera's optical axis (``x -> -x``).

    Args:
        bev: ``... x Z x X`` tensor on a :class:`BEVGrid` symmetric about ``x = 0``.

    Returns:
        Tensor of the same shape with columns reversed.
    """
    return torch.flip(bev, dims=(-1, ))
