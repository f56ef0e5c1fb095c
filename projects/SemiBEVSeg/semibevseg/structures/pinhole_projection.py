"""Pinhole projection of camera-frame points and the camera's field of view, for numpy arrays and torch tensors.

Camera frame: x right, y down, z forward. A point ``(x, y, z)`` with ``z > 0`` lands on the continuous pixel
``u = fx x / z + cx``, ``v = fy y / z + cy`` (pixel convention of :mod:`.camera_geometry`: an image of width
``W`` spans ``[0, W]``); K is skew-free, as every camera of nuScenes and of the synthetic world. This module
is the one place that writes the formula: the view transformers, the label renderer and the demo call
:func:`project_to_image` and :func:`field_of_view_mask`.

Numerics: the normalised coordinates ``x / z`` and ``y / z`` come first, then ``fx (x / z) + cx``, as
elementwise operations. Those are not autocast ops, so float32 inputs give float32 pixels under
``torch.autocast`` too (a matmul would run in bfloat16 there and misplace pixels by several px at
``u = 800``), and they keep autograd. ``x / z fx + cx`` is also the order of PON's label script, so its
field-of-view test (``right_open=True``) is reproduced bit for bit.
"""
from typing import Optional, Tuple, Union

import numpy as np
import torch

ArrayLike = Union[np.ndarray, torch.Tensor]


def _as_common_type(K: ArrayLike, points: ArrayLike) -> Tuple[ArrayLike, ArrayLike]:
    """Both as float64 arrays, or both as tensors of their promoted dtype (at least float32)."""
    if not isinstance(K, torch.Tensor) and not isinstance(points, torch.Tensor):
        return np.asarray(K, dtype=np.float64), np.asarray(points, dtype=np.float64)
    device = points.device if isinstance(points, torch.Tensor) else K.device
    K, points = torch.as_tensor(K, device=device), torch.as_tensor(points, device=device)
    dtype = torch.promote_types(torch.promote_types(K.dtype, points.dtype), torch.float32)
    return K.to(dtype), points.to(dtype)


def _depth(points: ArrayLike, min_depth: Optional[float]) -> ArrayLike:
    """``z`` of ``... x 3`` points, clamped to at least ``min_depth`` when given."""
    depth = points[..., 2]
    if min_depth is None:
        return depth
    return depth.clamp(min=min_depth) if isinstance(depth, torch.Tensor) else np.maximum(depth, min_depth)


def bev_plane_points(x: ArrayLike, z: ArrayLike) -> ArrayLike:
    """Camera-frame points ``(x, 0, z)`` of BEV-plane positions (the BEV plane is the camera's x-z plane).

    Args:
        x: Lateral coordinates in metres, any shape broadcasting with ``z`` (e.g. ``X`` and ``Z x 1``).
        z: Depths in metres.

    Returns:
        ``... x 3`` points of the broadcast shape ``...``: a float64 array, or a tensor of ``x``'s dtype.
    """
    if isinstance(x, torch.Tensor) or isinstance(z, torch.Tensor):
        x, z = torch.broadcast_tensors(torch.as_tensor(x), torch.as_tensor(z))
        return torch.stack([x, torch.zeros_like(x), z.to(x.dtype)], dim=-1)
    x, z = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(z, dtype=np.float64))
    return np.stack([x, np.zeros_like(x), z], axis=-1)


def project_to_image(K: ArrayLike, points: ArrayLike, min_depth: Optional[float] = None) -> ArrayLike:
    """Continuous pixels ``(fx x / z + cx, fy y / z + cy)`` of camera-frame points.

    Args:
        K: ``... x 3 x 3`` (or ``... x 4 x 4``) skew-free intrinsics; their leading dimensions broadcast
            against the points' (numpy rules): ``B x 1 x 1 x 3 x 3`` with ``D x X x 3`` points gives
            ``B x D x X x 2``.
        points: ``... x 3`` camera-frame points ``(x, y, z)``.
        min_depth: Clamp depths to at least this, so that points at or behind the camera get finite pixels
            (meaningless ones: mask them with :func:`field_of_view_mask`). Without it such points get
            infinite or mirrored pixels.

    Returns:
        ``... x 2`` pixels ``(u, v)``: float64 for numpy inputs; for tensors the promoted dtype of ``K``
        and ``points``, at least float32 (also under autocast).
    """
    K, points = _as_common_type(K, points)
    depth = _depth(points, min_depth)
    u = points[..., 0] / depth * K[..., 0, 0] + K[..., 0, 2]
    v = points[..., 1] / depth * K[..., 1, 1] + K[..., 1, 2]
    return torch.stack([u, v], dim=-1) if isinstance(u, torch.Tensor) else np.stack([u, v], axis=-1)


def field_of_view_mask(K: ArrayLike,
                       points: ArrayLike,
                       width: Union[float, ArrayLike],
                       height: Optional[Union[float, ArrayLike]] = None,
                       min_depth: float = 0.0,
                       right_open: bool = False) -> ArrayLike:
    """Whether camera-frame points lie ahead of the camera and project inside the image.

    A point is inside when ``z > min_depth`` and ``0 <= u <= W`` (and ``0 <= v <= H`` when ``height`` is
    given): the image's continuous extent, its border included. The test is evaluated on ``x / z``
    against the edges' ``-cx / fx`` and ``(W - cx) / fx``: two comparisons per point and camera, where
    projecting every BEV cell for every camera would cost the label renderer several times its run time.

    Args:
        K: ``... x 3 x 3`` skew-free intrinsics, broadcast as in :func:`project_to_image`.
        points: ``... x 3`` camera-frame points (:func:`bev_plane_points` for BEV cells).
        width: Image width ``W`` in pixels, a number or an array broadcasting against ``...``.
        height: Image height ``H``; None tests the horizontal field of view only (BEV cells).
        min_depth: Points with ``z`` at or below this are behind the camera.
        right_open: PON's label-script test ``0 <= u < W`` (and ``v < H``) instead, evaluated as PON did:
            ``u = x / z * fx + cx``.

    Returns:
        ``...`` bool mask (an array or a tensor, as ``points``).
    """
    K, points = _as_common_type(K, points)
    depth = _depth(points, min_depth)
    mask = points[..., 2] > min_depth
    for row, size in [(0, width)] + ([] if height is None else [(1, height)]):
        with np.errstate(divide='ignore', invalid='ignore'):  # points at z = 0 are masked by their depth
            normalised = points[..., row] / depth
        focal, centre = K[..., row, row], K[..., row, 2]
        if right_open:
            pixel = normalised * focal + centre
            mask = mask & (pixel >= 0) & (pixel < size)
        else:
            mask = mask & (normalised >= -centre / focal) & (normalised <= (size - centre) / focal)
    return mask
