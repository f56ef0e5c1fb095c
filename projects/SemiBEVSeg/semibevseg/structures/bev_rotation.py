"""Rotating BEV maps about the camera origin: one cell mapping for numpy labels and torch maps.

Conjoint rotation rotates the labels of a yawed camera (numpy, in the data pipeline); BEV-space augmentation
rotates and mirrors features and targets (torch, in the model). Both resample each output cell at the
pre-image ``A^T p`` of its centre ``p``, with ``A`` the x-z block of :func:`yaw_rotation`.
"""
import math
from typing import Tuple, Union

import numpy as np
import torch
import torch.nn.functional as F

from .bev_grid import BEVGrid

ArrayLike = Union[np.ndarray, torch.Tensor]


def bev_rotation_matrix(alpha: Union[float, torch.Tensor]) -> ArrayLike:
    """``2 x 2`` matrix ``A`` taking ``(x, z)`` of the original camera frame to the frame yawed by ``alpha``.

    The x-z block of :func:`yaw_rotation`: ``x' = cos(alpha) x - sin(alpha) z``,
    ``z' = sin(alpha) x + cos(alpha) z``.

    Args:
        alpha: One yaw in radians (a numpy ``2 x 2`` float64 matrix comes back) or a tensor of ``B`` yaws
            (a ``B x 2 x 2`` tensor of its dtype and device).

    Returns:
        ``A``, ``2 x 2`` or ``B x 2 x 2``.
    """
    if isinstance(alpha, torch.Tensor):
        cos, sin, stack = torch.cos(alpha), torch.sin(alpha), torch.stack
    else:
        cos, sin, stack = math.cos(alpha), math.sin(alpha), np.stack
    return stack([stack([cos, -sin], -1), stack([sin, cos], -1)], -2)


def bev_rotation_sources(x: ArrayLike, z: ArrayLike, matrices: ArrayLike) -> Tuple[ArrayLike, ArrayLike]:
    """Where the cells of a map transformed by ``A`` take their values from: ``A^T`` of their centres.

    ``A`` is orthogonal (a rotation from :func:`bev_rotation_matrix`, possibly mirrored), so ``A^T`` is the
    inverse map. Numpy and torch inputs alike.

    Args:
        x: ``Z x X`` metric x of the output cell centres.
        z: ``Z x X`` metric z of the output cell centres.
        matrices: ``2 x 2`` or ``B x 2 x 2`` matrices ``A``.

    Returns:
        ``(x_source, z_source)``, each ``Z x X`` (one matrix) or ``B x Z x X``.
    """
    entries = matrices[..., None, None, :, :]  # broadcast each entry over the Z x X cells
    return (entries[..., 0, 0] * x + entries[..., 1, 0] * z, entries[..., 0, 1] * x + entries[..., 1, 1] * z)


def rotate_bev_label(labels: np.ndarray, valid: np.ndarray, alpha: float,
                     grid: BEVGrid) -> Tuple[np.ndarray, np.ndarray]:
    """BEV label in the frame of the camera yawed by ``alpha`` (rotation about the camera origin).

    Each output cell takes the label of the input cell containing the pre-image of its centre (nearest);
    cells whose pre-image lies outside the grid are invalid and carry no class.

    Args:
        labels: ``C x Z x X`` boolean class masks.
        valid: ``Z x X`` boolean validity.
        alpha: Yaw in radians (:func:`yaw_rotation` convention).
        grid: The grid both maps live on.

    Returns:
        ``(labels, valid)`` rotated, same shapes and dtype.
    """
    x_out, z_out = grid.cell_centres()
    x_src, z_src = bev_rotation_sources(x_out, z_out, bev_rotation_matrix(alpha))
    col, row = grid.metric_to_cell(x_src, z_src)
    col, row = np.floor(col).astype(np.int64), np.floor(row).astype(np.int64)
    inside = (col >= 0) & (col < grid.num_cols) & (row >= 0) & (row < grid.num_rows)
    source = np.where(inside, row * grid.num_cols + col, 0).ravel()
    # One flat gather per map (about twice as fast as fancy indexing with row and column arrays).
    rotated_labels = np.take(labels.reshape(labels.shape[0], -1), source, axis=1).reshape(labels.shape)
    rotated_valid = np.take(valid.ravel(), source).reshape(valid.shape)
    return rotated_labels & inside[None], rotated_valid & inside


def warp_bev_maps(bev: torch.Tensor,
                  matrices: torch.Tensor,
                  grid: BEVGrid,
                  mode: str = 'bilinear') -> Tuple[torch.Tensor, torch.Tensor]:
    """Resample ``B x C x Z x X`` maps into the frame each sample's ``A`` takes the original one to.

    Args:
        bev: Maps on a grid with ``grid``'s extents at any square resolution (e.g. 98 x 100 features,
            196 x 200 labels).
        matrices: ``B x 2 x 2`` orthogonal matrices ``A`` (:func:`bev_rotation_matrix`, possibly mirrored).
        grid: Extents of the maps (its resolution is not used).
        mode: ``'bilinear'`` for features and probabilities, ``'nearest'`` for labels.

    Returns:
        ``(warped, inside)``: ``B x C x Z x X`` (zero where the source is off the grid) and the
        ``B x 1 x Z x X`` bool mask of cells whose source lies on the grid.
    """
    rows, cols = bev.shape[-2:]
    resolution = (grid.x_max - grid.x_min) / cols
    if abs((grid.z_max - grid.z_min) / resolution - rows) > 1e-6:
        raise ValueError(f'a {rows} x {cols} map does not tile the grid {grid.to_dict()} with square cells')
    # Sampling locations in float64: float32 metres put centres ~1e-5 cells off.
    x, z = grid.with_resolution(resolution).cell_centres_tensor(bev.device, torch.float64)
    x_src, z_src = bev_rotation_sources(x, z, matrices.to(torch.float64))
    grid_x = 2 * (x_src - grid.x_min) / (grid.x_max - grid.x_min) - 1
    grid_z = 2 * (z_src - grid.z_min) / (grid.z_max - grid.z_min) - 1
    sampling = torch.stack([grid_x, grid_z], -1)
    warped = F.grid_sample(bev, sampling.to(bev.dtype), mode=mode, padding_mode='zeros', align_corners=False)
    inside = ((grid_x.abs() <= 1) & (grid_z.abs() <= 1))[:, None]
    return warped, inside
