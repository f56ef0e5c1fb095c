"""Pinhole-camera helpers: intrinsics under resize and flip, and the yaw homography.

Pixel convention (continuous): pixel with integer index ``i`` covers ``[i, i + 1)`` and has its centre
at ``u = i + 0.5``; an image of width ``W`` spans ``[0, W]``. This is the convention of
``torch.nn.functional.grid_sample(align_corners=False)`` and of ``cv2.resize``, so a resize by ``s``
scales K's rows exactly and a horizontal flip maps ``u -> W - u`` (``cx' = W - cx``).

Feature levels: a same-padded strided stack (ResNet's stem conv 7x7 s2 p3, max-pool 3x3 s2 p1, the
stride-2 3x3 p1 and 1x1 s2 convs of its stages, FPN P6 / P7 as 3x3 s2 p1 convs) centres output index
``j`` of a level with stride ``s`` on input pixel index ``s j``, i.e. on ``u = s j + 0.5``: the first pixel
of each stride, not the middle ``s (j + 0.5)`` of the span. A level has ``ceil(W / s)`` columns, so the
last one may reach past the image. :func:`feature_centre_pixel` and :func:`pixel_to_feature` hold this
convention for columns and rows alike.
"""
import math
from typing import Union

import numpy as np
import torch

ArrayLike = Union[np.ndarray, torch.Tensor]


def _as_float_copy(K: ArrayLike) -> ArrayLike:
    if isinstance(K, torch.Tensor):
        return K.clone().to(torch.promote_types(K.dtype, torch.float32))
    return np.array(K, dtype=np.float64, copy=True)


def check_intrinsics(K: ArrayLike, name: str = 'cam2img') -> None:
    """Raise ``ValueError`` naming ``name`` unless ``K`` is a 3 x 3 pinhole matrix with positive focals."""
    K_np = K.detach().cpu().numpy() if isinstance(K, torch.Tensor) else np.asarray(K, dtype=np.float64)
    if K_np.shape[-2:] != (3, 3) and K_np.shape[-2:] != (4, 4):
        raise ValueError(f'{name} must be a 3 x 3 (or 4 x 4) intrinsics matrix, got shape {K_np.shape}')
    if not np.all(np.isfinite(K_np)):
        raise ValueError(f'{name} has non-finite entries: {K_np.tolist()}')
    fx, fy = K_np[..., 0, 0], K_np[..., 1, 1]
    if np.any(fx <= 0) or np.any(fy <= 0):
        raise ValueError(f'{name} focal lengths must be positive, got fx={fx.tolist()} fy={fy.tolist()}')


def scale_intrinsics(K: ArrayLike, scale_x: float, scale_y: float) -> ArrayLike:
    """K of an image resized by ``scale_x`` horizontally and ``scale_y`` vertically (new copy).

    Args:
        K: ``... x 3 x 3`` intrinsics.
        scale_x: ``W' / W``.
        scale_y: ``H' / H``.
    """
    K = _as_float_copy(K)
    K[..., 0, :] *= scale_x
    K[..., 1, :] *= scale_y
    return K


def flip_intrinsics(K: ArrayLike, width: Union[float, ArrayLike]) -> ArrayLike:
    """K of the horizontally flipped image, never modifying ``K`` in place.

    Flipping ``u -> W - u`` keeps fx positive and mirrors the scene (``x -> -x`` in the camera frame),
    so only the principal point moves: ``cx' = W - cx``. (The reference code edited K in place and
    handed the flipped ``cx`` to the teacher; returning a copy rules that out.)

    Args:
        K: ``... x 3 x 3`` intrinsics.
        width: Image width ``W`` in pixels, a number or a ``...`` shaped array.
    """
    K = _as_float_copy(K)
    K[..., 0, 2] = width - K[..., 0, 2]
    return K


def yaw_rotation(alpha: float) -> np.ndarray:
    """Rotation by ``alpha`` radians about the camera y axis (down), as a 3 x 3 matrix.

    ``R @ p`` expresses a point ``p`` of the original camera frame in the frame of a camera yawed by
    ``alpha``: for positive ``alpha`` a point straight ahead moves to negative x (the virtual camera
    turned to the right, i.e. towards +x).
    """
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def yaw_homography(K: np.ndarray, alpha: float) -> np.ndarray:
    """Homography ``H1 = K R K^-1`` taking original pixels to the pixels of the camera yawed by ``alpha``.

    Args:
        K: 3 x 3 intrinsics (unchanged by the rotation).
        alpha: Yaw in radians, same sign convention as :func:`yaw_rotation`.

    Returns:
        3 x 3 homography in continuous pixel coordinates.
    """
    K = np.asarray(K, dtype=np.float64)[:3, :3]
    return K @ yaw_rotation(alpha) @ np.linalg.inv(K)


def feature_centre_pixel(index: Union[float, ArrayLike], stride: int) -> Union[float, ArrayLike]:
    """Continuous input pixel ``s * index + 0.5`` on which feature column (or row) ``index`` is computed.

    Args:
        index: Feature column or row index (any shape).
        stride: Input pixels per feature column of the level.

    Returns:
        Input-pixel coordinate of the same shape.
    """
    return stride * index + 0.5


def pixel_to_feature(pixel: Union[float, ArrayLike], stride: int) -> Union[float, ArrayLike]:
    """Continuous feature coordinate of an input pixel coordinate, inverse of :func:`feature_centre_pixel`.

    The result is in the ``grid_sample(align_corners=False)`` frame of the feature map, where index ``j``
    spans ``[j, j + 1)`` and has its centre at ``j + 0.5``: dividing it by the level's width ``W_l``
    gives mmcv's deformable-attention location, ``2 f / W_l - 1`` the ``grid_sample`` one.

    Args:
        pixel: Continuous input-pixel coordinate ``u`` (or ``v``), any shape.
        stride: Input pixels per feature column of the level.

    Returns:
        ``(u - 0.5) / s + 0.5``, same shape.
    """
    return (pixel - 0.5) / stride + 0.5
