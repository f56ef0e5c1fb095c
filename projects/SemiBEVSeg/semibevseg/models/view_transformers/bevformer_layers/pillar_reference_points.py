"""Reference points of BEVFormer-style queries: a pillar of camera-frame points per BEV cell, projected.

Built on the shared conventions (architecture.md): cell centres from :class:`BEVGrid`, the camera frame
(x right, y down, z forward), continuous pixels (an image of width ``W`` spans ``[0, W]``) and feature
column ``j`` of a stride-``s`` level computed at ``u = s j + 0.5``. ``mmcv.ops.MultiScaleDeformableAttention``
samples level ``l`` at ``grid_sample(align_corners=False)`` position ``f / W_l``, with ``f`` the continuous
feature column (:func:`pixel_to_feature`) and ``W_l`` the level's own width, so each level gets its own
normalised reference point: ``u / W`` would be half a stride off (and more where ``W_l != W / s``).
"""
from typing import Sequence, Tuple

import torch

from ....structures import BEVGrid, field_of_view_mask, pixel_to_feature, project_to_image


def pillar_points(grid: BEVGrid,
                  heights: Sequence[float],
                  device: torch.device = torch.device('cpu'),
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


def project_pillar_points(points: torch.Tensor,
                          cam2img: torch.Tensor,
                          img_shape: Tuple[int, int],
                          min_depth: float = 1e-5) -> Tuple[torch.Tensor, torch.Tensor]:
    """Project pillar points into each sample's image and mask those the camera cannot see.

    Args:
        points: ``N x D x 3`` camera-frame points (see :func:`pillar_points`).
        cam2img: ``B x 3 x 3`` intrinsics of the network input (``B x 4 x 4`` is cut to 3 x 3).
        img_shape: ``(H, W)`` of the network input in pixels.
        min_depth: Points with camera ``z`` at or below this are behind the camera.

    Returns:
        ``(pixels, visible)``: ``B x N x D x 2`` continuous input pixels ``(u, v)`` (finite everywhere;
        meaningful only where visible) and the ``B x N x D`` boolean mask of points in front of the
        camera whose pixel lies inside ``[0, W] x [0, H]``.
    """
    if cam2img.dim() != 3 or cam2img.shape[-2:] not in ((3, 3), (4, 4)):
        raise ValueError(f'cam2img must be B x 3 x 3 intrinsics, got shape {tuple(cam2img.shape)}')
    if len(img_shape) != 2 or min(img_shape) <= 0:
        raise ValueError(f'img_shape must be (H, W) with positive sizes, got {img_shape}')
    height, width = float(img_shape[0]), float(img_shape[1])
    intrinsics = cam2img[:, None, None, :3, :3].to(points.dtype)  # B x 1 x 1 x 3 x 3, against N x D x 3
    pixels = project_to_image(intrinsics, points, min_depth=min_depth)
    return pixels, field_of_view_mask(intrinsics, points, width, height, min_depth=min_depth)


def level_reference_points(pixels: torch.Tensor, spatial_shapes: torch.Tensor, strides: Sequence[int]) -> torch.Tensor:
    """Deformable-attention locations of input pixels on every feature level.

    A pixel beyond the outermost computed cell centres (``u < 0.5`` or past ``s (W_l - 1) + 0.5``: up to
    ``s - 1`` pixels at the right and bottom edges of the image) is moved onto the outermost centre, so it
    reads that cell rather than mmcv's zero padding, alike on both sides of the image.

    Args:
        pixels: ``... x 2`` continuous input pixels ``(u, v)``.
        spatial_shapes: ``L x 2`` ``(H_l, W_l)`` of the levels (the normalisation of mmcv's sampler).
        strides: ``L`` input pixels per feature cell of each level.

    Returns:
        ``... x L x 2`` normalised ``(f_u / W_l, f_v / H_l)``, ``f`` the continuous feature coordinate.
    """
    stride = pixels.new_tensor(list(strides)).unsqueeze(-1)  # L x 1
    sizes = spatial_shapes.flip(-1).to(pixels.dtype)  # L x 2, (W_l, H_l)
    feature = pixel_to_feature(pixels.unsqueeze(-2), stride)  # ... x L x 2
    feature = torch.minimum(torch.clamp(feature, min=0.5), sizes - 0.5)
    return feature / sizes


def bev_self_reference_points(grid: BEVGrid,
                              device: torch.device = torch.device('cpu'),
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
