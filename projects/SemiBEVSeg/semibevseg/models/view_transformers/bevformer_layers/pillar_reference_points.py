"""Reference points of BEVFormer-style queries: a pillar of camera-frame points per BEV cell, projected.

Built on the shared conventions (architecture.md): cell centres from :class:`BEVGrid`, the camera frame
(x right, y down, z forward) and continuous pixels (an image of width ``W`` spans ``[0, W]``), so a
point projecting to ``u`` has normalised coordinate ``u / W``, which is the ``grid_sample
(align_corners=False)`` position that ``mmcv.ops.MultiScaleDeformableAttention`` samples on every level.
"""
from typing import Sequence, Tuple

import torch

from ....structures import BEVGrid


def pillar_points(grid: BEVGrid, heights: Sequence[float], device: torch.device = torch.device('cpu'),
                  dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """Camera-frame points of every cell's pillar.

    Args:
        grid: Query grid; query ``n = i * X + j`` sits at the centre of cell ``(i, j)``.
        heights: Camera-frame ``y`` (metres, down positive) of each pillar point, length ``D``.
        device: Device of the result.
        dtype: Floating dtype of the result.

    Returns:
        ``N x D x 3`` points ``(x, y, z)`` with ``N = Z * X`` in row-major cell order.
    """
    x, z = grid.cell_centres_tensor(device=device, dtype=dtype)  # Z x X each
    y = torch.as_tensor(list(heights), device=device, dtype=dtype)  # D
    num_heights = y.numel()
    x = x.reshape(-1, 1).expand(-1, num_heights)
    z = z.reshape(-1, 1).expand(-1, num_heights)
    return torch.stack([x, y.expand_as(x), z], dim=-1)


def project_pillar_points(points: torch.Tensor, cam2img: torch.Tensor, img_shape: Tuple[int, int],
                          min_depth: float = 1e-5) -> Tuple[torch.Tensor, torch.Tensor]:
    """Project pillar points into each sample's image and mask those the camera cannot see.

    Args:
        points: ``N x D x 3`` camera-frame points (see :func:`pillar_points`).
        cam2img: ``B x 3 x 3`` intrinsics of the network input (``B x 4 x 4`` is cut to 3 x 3).
        img_shape: ``(H, W)`` of the network input in pixels.
        min_depth: Points with camera ``z`` at or below this are behind the camera.

    Returns:
        ``(reference_points, visible)``: ``B x N x D x 2`` image positions ``(u / W, v / H)``
        (finite everywhere; meaningful only where visible) and the ``B x N x D`` boolean mask of
        points in front of the camera whose pixel lies inside ``[0, W] x [0, H]``.
    """
    if cam2img.dim() != 3 or cam2img.shape[-2:] not in ((3, 3), (4, 4)):
        raise ValueError(f'cam2img must be B x 3 x 3 intrinsics, got shape {tuple(cam2img.shape)}')
    if len(img_shape) != 2 or min(img_shape) <= 0:
        raise ValueError(f'img_shape must be (H, W) with positive sizes, got {img_shape}')
    height, width = float(img_shape[0]), float(img_shape[1])
    intrinsics = cam2img[:, :3, :3].to(points.dtype)
    homogeneous = torch.einsum('bij,ndj->bndi', intrinsics, points)  # B x N x D x 3
    depth = homogeneous[..., 2]
    in_front = depth > min_depth
    pixels = homogeneous[..., :2] / depth.clamp(min=min_depth).unsqueeze(-1)
    reference_points = pixels / pixels.new_tensor([width, height])
    inside = ((reference_points >= 0) & (reference_points <= 1)).all(dim=-1)
    return reference_points, in_front & inside


def bev_self_reference_points(grid: BEVGrid, device: torch.device = torch.device('cpu'),
                              dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """Normalised position of each query on its own grid, for deformable BEV self-attention.

    Returns:
        ``N x 2`` positions ``((j + 0.5) / X, (i + 0.5) / Z)``: the centre of cell ``(i, j)`` of a
        ``Z x X`` map sampled with ``grid_sample(align_corners=False)``.
    """
    num_rows, num_cols = grid.shape
    rows = (torch.arange(num_rows, device=device, dtype=dtype) + 0.5) / num_rows
    cols = (torch.arange(num_cols, device=device, dtype=dtype) + 0.5) / num_cols
    rows, cols = torch.meshgrid(rows, cols, indexing='ij')
    return torch.stack([cols.reshape(-1), rows.reshape(-1)], dim=-1)
