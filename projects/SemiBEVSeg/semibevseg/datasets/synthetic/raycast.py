"""Ray casting against the world's surfaces: the ground plane z = 0 and upright boxes (slab test).

Shared by the camera renderer and the lidar so both see exactly the same geometry.
"""
from dataclasses import dataclass
from typing import Tuple

import numpy as np


@dataclass
class Box:
    """An upright box in some frame.

    Attributes:
        centre: ``3`` centre.
        axes: ``3 x 3`` rotation whose columns are the box's length, width and height axes.
        half_extents: ``3`` half length, half width, half height.
    """

    centre: np.ndarray
    axes: np.ndarray
    half_extents: np.ndarray

    def corners(self) -> np.ndarray:
        """The eight corners, ``8 x 3``."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
        return self.centre + (signs * self.half_extents) @ self.axes.T


def box_from_pose(centre_xy: np.ndarray, yaw: float, size: Tuple[float, float, float]) -> Box:
    """A map-frame box standing on the ground.

    Args:
        centre_xy: ``2`` centre of the footprint.
        yaw: Heading of the box's length axis.
        size: nuScenes ``(width, length, height)``.
    """
    width, length, height = size
    c, s = np.cos(yaw), np.sin(yaw)
    axes = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return Box(np.array([centre_xy[0], centre_xy[1], height / 2]), axes, np.array([length / 2, width / 2, height / 2]))


def ray_ground(origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Ray parameter where rays ``origin + t * direction`` meet the plane z = 0 (``inf`` if never, t > 0).

    Args:
        origin: ``3`` ray origin (above the ground).
        directions: ``N x 3`` directions.

    Returns:
        ``N`` ray parameters.
    """
    dz = directions[:, 2]
    t = np.full(len(directions), np.inf, dtype=directions.dtype)
    down = dz < 0
    t[down] = -origin[2] / dz[down]
    return t


def ray_box(origin: np.ndarray, directions: np.ndarray, box: Box) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where rays enter a box (slab test).

    Args:
        origin: ``3`` common ray origin, outside the box.
        directions: ``N x 3`` ray directions (any length; ``t`` is in units of them).
        box: The box, in the same frame.

    Returns:
        ``(t_enter N, face N, local_hit N x 3)``: ray parameter of the entry point (``inf`` for a miss),
        index of the entered face's axis (0 length, 1 width, 2 height; sign from the ray), and the entry
        point in box coordinates.
    """
    dtype = directions.dtype
    local_origin = ((origin - box.centre) @ box.axes).astype(dtype)  # 3
    local_dirs = directions @ box.axes.astype(dtype)  # N x 3
    half_extents = box.half_extents.astype(dtype)
    with np.errstate(divide='ignore', invalid='ignore'):
        inverse = 1.0 / local_dirs
        t_low = (-half_extents - local_origin) * inverse
        t_high = (half_extents - local_origin) * inverse
    t_near_axes = np.minimum(t_low, t_high)
    t_near = t_near_axes.max(axis=1)
    t_far = np.maximum(t_low, t_high).min(axis=1)
    hit = (t_near <= t_far) & (t_near > 0)
    face = t_near_axes.argmax(axis=1)
    t_enter = np.where(hit, t_near, np.inf)
    local_hit = local_origin + t_near[:, None] * local_dirs
    return t_enter, face, local_hit
