"""Camera images rendered from the world geometry with each camera's K and pose.

Per pixel a ray leaves the camera centre; it meets the ground plane z = 0 (textured by surface type from
the :class:`GroundRaster`, with mild noise and distance haze) or the sky, and boxes (slab test, shaded by
face orientation with darkened edges) overwrite it where they are nearer (z-buffer on camera depth, so
the nearest surface wins). Rays are built with z = 1 in the camera frame, so the ray parameter *is* the
camera depth. The ground is the image of a plane, so its per-pixel lookup is one homography warp of the
ground raster (``cv2.warpPerspective``, nearest cell) rather than a ray intersection per pixel.
For speed the image is rendered at ``render_scale`` of 1600 x 900 (pixel centres at the matching
full-resolution positions, continuous convention) and upsampled with bilinear interpolation, which keeps
the geometry exact at the full resolution.
"""
from typing import Sequence, Tuple

import cv2
import numpy as np

from .catalog import HAZE, SKY_HORIZON, SKY_ZENITH
from .ground import RASTER_RESOLUTION, GroundRaster
from .raycast import Box, ray_box

JPEG_QUALITY = 92
HAZE_DISTANCE_M = 320.0
LIGHT_DIRECTION = np.array([0.35, 0.55, 0.76])  # towards the sun, map frame
EDGE_WIDTH_M = 0.04
MAX_BOX_DEPTH_M = 90.0


class CameraRays:
    """Camera-frame ray directions of every rendered pixel of one camera.

    Args:
        intrinsics: 3 x 3 K of the full-resolution image (continuous pixel convention).
        width: Full image width in pixels.
        height: Full image height in pixels.
        render_scale: Fraction of the full resolution actually rendered.
    """

    def __init__(self, intrinsics: np.ndarray, width: int, height: int, render_scale: float) -> None:
        self.intrinsics = np.asarray(intrinsics, dtype=np.float64)
        self.width, self.height = width, height
        self.render_width = int(round(width * render_scale))
        self.render_height = int(round(height * render_scale))
        # Centre of rendered pixel (i, j) in full-resolution continuous coordinates.
        u = (np.arange(self.render_width) + 0.5) * (width / self.render_width)
        v = (np.arange(self.render_height) + 0.5) * (height / self.render_height)
        uu, vv = np.meshgrid(u, v)
        pixels = np.stack([uu, vv, np.ones_like(uu)], axis=-1).reshape(-1, 3)
        self.directions = (pixels @ np.linalg.inv(self.intrinsics).T).astype(np.float32)  # N x 3, z = 1
        self.ray_lengths = np.linalg.norm(self.directions, axis=1)  # N

    def region(self, rows: Tuple[int, int], cols: Tuple[int, int]) -> np.ndarray:
        """Flat pixel indices of a rendered-resolution window ``rows x cols`` (half-open ranges)."""
        r = np.arange(*rows)
        c = np.arange(*cols)
        return (r[:, None] * self.render_width + c[None, :]).reshape(-1)


_BOX_EDGES = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count('1') == 1]
_NEAR_PLANE_M = 0.05


def _box_window(box_cam: Box, rays: CameraRays) -> Tuple[Tuple[int, int], Tuple[int, int]]:
    """Rendered-pixel window covering the projection of the part of the box in front of the camera."""
    corners = box_cam.corners()
    in_front = corners[:, 2] > _NEAR_PLANE_M
    if not in_front.any():
        return (0, 0), (0, 0)
    points = [corners[in_front]]
    # Where edges cross the near plane: the clipped box's projection is the hull of these and the corners.
    for a, b in _BOX_EDGES:
        if in_front[a] != in_front[b]:
            w = (_NEAR_PLANE_M - corners[a, 2]) / (corners[b, 2] - corners[a, 2])
            points.append(corners[a] + w * (corners[b] - corners[a]))
    uvw = np.vstack(points) @ rays.intrinsics.T
    u, v = uvw[:, 0] / uvw[:, 2], uvw[:, 1] / uvw[:, 2]
    scale_x, scale_y = rays.render_width / rays.width, rays.render_height / rays.height
    c0 = int(np.clip(np.floor(u.min() * scale_x) - 1, 0, rays.render_width))
    c1 = int(np.clip(np.ceil(u.max() * scale_x) + 1, 0, rays.render_width))
    r0 = int(np.clip(np.floor(v.min() * scale_y) - 1, 0, rays.render_height))
    r1 = int(np.clip(np.ceil(v.max() * scale_y) + 1, 0, rays.render_height))
    return (r0, r1), (c0, c1)


def _ground_homography(rays: CameraRays, rotation: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """3 x 3 map from rendered pixels (cv2 integer centres) to ground-raster cells (cv2 integer centres).

    A ray ``d`` meets z = 0 at ``c - c_z d / d_z``, i.e. homogeneously ``[c_x d_z - c_z d_x,
    c_y d_z - c_z d_y, d_z]``; rendered pixel ``(i, j)`` has full-resolution centre ``((j + 0.5) / s_x,
    (i + 0.5) / s_y)``; raster cell ``j`` is centred at ``x = (j + 0.5) * res``.
    """
    scale_x, scale_y = rays.render_width / rays.width, rays.render_height / rays.height
    pixels = np.array([[1.0 / scale_x, 0.0, 0.5 / scale_x], [0.0, 1.0 / scale_y, 0.5 / scale_y], [0.0, 0.0, 1.0]])
    to_ground = np.array([[-centre[2], 0.0, centre[0]], [0.0, -centre[2], centre[1]], [0.0, 0.0, 1.0]])
    to_cells = np.array([[1.0 / RASTER_RESOLUTION, 0.0, -0.5], [0.0, 1.0 / RASTER_RESOLUTION, -0.5], [0.0, 0.0, 1.0]])
    return to_cells @ to_ground @ rotation @ np.linalg.inv(rays.intrinsics) @ pixels


def render_camera(rays: CameraRays, camera_to_map: np.ndarray, ground: GroundRaster, boxes: Sequence[Box],
                  box_colours: Sequence[Tuple[int, int, int]]) -> np.ndarray:
    """Render one camera image.

    Args:
        rays: The camera's pixel rays.
        camera_to_map: 4 x 4 transform of camera-frame points into the map frame.
        ground: Surface raster of the location.
        boxes: Map-frame boxes to draw.
        box_colours: RGB colour of each box.

    Returns:
        ``H x W x 3`` uint8 BGR image at full resolution.
    """
    rotation = camera_to_map[:3, :3]
    centre = camera_to_map[:3, 3]
    down = rays.directions @ rotation[2].astype(np.float32)  # N, map-frame z of each ray
    depth = np.full(len(down), np.inf, dtype=np.float32)  # N, camera depth (inf: sky)
    on_ground = down < 0
    depth[on_ground] = -centre[2] / down[on_ground]
    appearance = cv2.warpPerspective(
        ground.appearance,
        _ground_homography(rays, rotation, centre), (rays.render_width, rays.render_height),
        flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=ground.background_appearance)
    colour = ground.colour_table[appearance.reshape(-1)]
    haze = np.exp(np.minimum(depth, np.float32(1e6)) * rays.ray_lengths * np.float32(-1.0 / HAZE_DISTANCE_M))
    colour *= haze[:, None]
    colour += np.asarray(HAZE, dtype=np.float32) * (1.0 - haze)[:, None]
    sky_weight = np.sqrt(np.clip(down[~on_ground] / rays.ray_lengths[~on_ground], 0.0, 1.0))[:, None]
    colour[~on_ground] = np.asarray(SKY_HORIZON, dtype=np.float32) * (1.0 - sky_weight) + \
        np.asarray(SKY_ZENITH, dtype=np.float32) * sky_weight

    map_to_camera_rotation = rotation.T
    for box, box_colour in zip(boxes, box_colours):
        box_cam = Box((box.centre - centre) @ rotation, map_to_camera_rotation @ box.axes, box.half_extents)
        if box_cam.centre[2] < -np.linalg.norm(box.half_extents) or \
                np.linalg.norm(box_cam.centre) > MAX_BOX_DEPTH_M:
            continue
        rows, cols = _box_window(box_cam, rays)
        if rows[1] <= rows[0] or cols[1] <= cols[0]:
            continue
        index = rays.region(rows, cols)
        t_enter, face, local_hit = ray_box(np.zeros(3, dtype=np.float32), rays.directions[index], box_cam)
        nearer = t_enter < depth[index]
        if not nearer.any():
            continue
        index, face, local_hit = index[nearer], face[nearer], local_hit[nearer]
        depth[index] = t_enter[nearer]
        # Entered face's outward normal points against the ray: its sign is that of the local hit coordinate.
        sign = np.sign(local_hit[np.arange(len(face)), face])
        normals = box.axes[:, face].T * sign[:, None]
        shade = 0.5 + 0.5 * np.clip(normals @ LIGHT_DIRECTION, 0.0, 1.0)
        # Darken pixels near an edge of the face (distance to the face border along the other two axes).
        margin = box.half_extents[None, :] - np.abs(local_hit)
        margin[np.arange(len(face)), face] = np.inf
        shade = np.where(margin.min(axis=1) < EDGE_WIDTH_M, shade * 0.65, shade)
        colour[index] = np.asarray(box_colour, dtype=np.float32) * shade[:, None].astype(np.float32)

    image = np.clip(colour + 0.5, 0, 255).astype(np.uint8).reshape(rays.render_height, rays.render_width, 3)
    if (rays.render_width, rays.render_height) != (rays.width, rays.height):
        image = cv2.resize(image, (rays.width, rays.height), interpolation=cv2.INTER_LINEAR)
    return image[..., ::-1].copy()


def encode_jpeg(image_bgr: np.ndarray) -> bytes:
    """JPEG bytes with fixed encoder settings (byte-identical output for identical pixels)."""
    ok, buffer = cv2.imencode(
        '.jpg', image_bgr,
        [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY, cv2.IMWRITE_JPEG_OPTIMIZE, 0, cv2.IMWRITE_JPEG_PROGRESSIVE, 0])
    if not ok:
        raise RuntimeError('cv2.imencode failed to encode a JPEG')
    return buffer.tobytes()
