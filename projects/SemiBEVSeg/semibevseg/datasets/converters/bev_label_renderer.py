"""Render one camera's PON-protocol BEV label from map polygons, boxes and one lidar sweep.

Geometry (docs/architecture.md, docs/data_protocol.md): the BEV plane is the camera's x-z plane; with
``T = ego_pose(cam) @ calibrated_sensor(cam)`` (camera -> map), ``T[[0, 1, 3]][:, [0, 2, 3]]`` maps
camera ``(x, z, 1)`` to map ``(x, y, 1)``, and ``BEVGrid.bev_to_camera_affine()`` maps continuous cell
coordinates ``(col, row, 1)`` to camera ``(x, z, 1)``.
"""
from dataclasses import dataclass
from typing import Dict, Optional, Sequence

import numpy as np
from shapely.affinity import affine_transform
from shapely.geometry import box

from ...structures import INVALID_BIT, NUM_BEV_CLASSES, BEVGrid, bev_plane_points, encode_bev_label, field_of_view_mask
from .map_layers import MapLayerGeometry
from .polygon_fill import fill_convex_pon, fill_rings_exact

LABEL_PROTOCOLS = ('exact', 'pon-convex')


@dataclass
class CameraLabelInputs:
    """Everything one camera's label depends on (map frame = nuScenes global frame, metres).

    Attributes:
        location: Map location name (key into the renderer's map geometries).
        cam_to_map: 4 x 4 camera -> map transform ``ego_pose(cam) @ calibrated_sensor(cam)``.
        cam2img: 3 x 3 original intrinsics K.
        image_width: Original image width in pixels (the horizontal field of view).
        box_footprints: ``B x 4 x 2`` map-frame ``(x, y)`` of each box's bottom corners.
        box_channels: ``B`` label channel of each box: its class index in ``BEV_CLASSES`` (4..13), or
            ``INVALID_BIT`` for boxes of categories outside the 10 detection classes.
        lidar_points: ``N x 3`` points of the keyframe's single LIDAR_TOP sweep, in the map frame or,
            when ``lidar_to_map`` is given, in the lidar frame (saves transforming them per keyframe).
        lidar_to_map: Optional 4 x 4 lidar -> map transform of ``lidar_points``.
    """

    location: str
    cam_to_map: np.ndarray
    cam2img: np.ndarray
    image_width: float
    box_footprints: np.ndarray
    box_channels: np.ndarray
    lidar_points: np.ndarray
    lidar_to_map: Optional[np.ndarray] = None


def bev_plane_affine(cam_to_map: np.ndarray) -> np.ndarray:
    """3 x 3 affine camera ``(x, z, 1)`` -> map ``(x, y, 1)`` (PON's ``T[[0, 1, 3]][:, [0, 2, 3]]``)."""
    return np.asarray(cam_to_map, dtype=np.float64)[[0, 1, 3]][:, [0, 2, 3]]


class OcclusionRays:
    """Single-sweep lidar occlusion: per angular bin, a cell is occluded when no return lies at or beyond it.

    Rays are bins of ``x / z`` of width ``res / z_max``, a point going to the nearest bin (``round``,
    as PON). The deepest return with positive depth is taken per bin.

    Args:
        grid: The BEV grid (ray width and extent).
        x: ``Z x X`` lateral coordinates of the sample points.
        z: ``Z x X`` depths of the sample points.
        pon_rays: Drop bin 0, as PON's ``rayid > 0`` did.
    """

    def __init__(self, grid: BEVGrid, x: np.ndarray, z: np.ndarray, pon_rays: bool = False) -> None:
        self.ray_width = grid.resolution / grid.z_max
        self.ray_offset = grid.x_min / self.ray_width
        self.num_rays = int(round((grid.x_max - grid.x_min) / self.ray_width))
        self.first_ray = 1 if pon_rays else 0
        self.z = z
        self.cell_rays = np.clip(np.round(x / z / self.ray_width - self.ray_offset), 0,
                                 self.num_rays - 1).astype(np.int64)

    def mask(self, point_x: np.ndarray, point_z: np.ndarray) -> np.ndarray:
        """Occluded cells of ``n`` cameras at once.

        Args:
            point_x: ``n x N`` camera-frame x of the lidar points, per camera.
            point_z: ``n x N`` camera-frame z (depth).

        Returns:
            ``n x Z x X`` bool, True where occluded.
        """
        point_x, point_z = np.atleast_2d(point_x), np.atleast_2d(point_z)
        ahead = point_z > 0
        depth = point_z[ahead]
        ray = point_x[ahead] / depth  # PON's x / z / ray_width - ray_offset, in place
        ray /= self.ray_width
        ray -= self.ray_offset
        np.rint(ray, out=ray)
        keep = (ray >= self.first_ray) & (ray < self.num_rays)
        first_bin = np.broadcast_to((np.arange(len(point_z)) * self.num_rays)[:, None], point_z.shape)[ahead]
        max_depth = np.zeros(len(point_z) * self.num_rays, dtype=point_z.dtype)
        np.maximum.at(max_depth, first_bin[keep] + ray[keep].astype(np.int64), depth[keep])
        # np.take: several times faster than fancy indexing for this gather.
        return np.take(max_depth.reshape(len(point_z), self.num_rays), self.cell_rays, axis=1) < self.z


class BEVLabelRenderer:
    """Renders uint16 BEV labels (``Z x X``, bits per ``BEV_CLASSES``, bit 14 invalid) per camera.

    ``protocol='exact'``: a cell is set when its centre lies inside a polygon or box footprint (holes
    removed), and the field of view and occlusion are sampled at cell centres. ``'pon-convex'``
    reproduces PON's ``make_nuscenes_labels.py``: polygons clipped to the BEV area, vertices rounded to
    whole cells, ``cv2.fillConvexPoly`` per ring (holes filled with 0 afterwards), field of view and
    occlusion sampled at cell corners.

    Args:
        map_geometries: Map layers per location.
        grid: The BEV grid.
        protocol: ``'exact'`` or ``'pon-convex'``.
    """

    def __init__(self,
                 map_geometries: Dict[str, MapLayerGeometry],
                 grid: BEVGrid = BEVGrid(),
                 protocol: str = 'exact') -> None:
        if protocol not in LABEL_PROTOCOLS:
            raise ValueError(f'unknown label protocol {protocol!r}, expected one of {LABEL_PROTOCOLS}')
        self.map_geometries = map_geometries
        self.grid = grid
        self.protocol = protocol
        if protocol == 'exact':
            x, z = grid.cell_centres()
        else:
            # PON samples cells at their near-left corners (np.arange(x1, x2, res)).
            z, x = np.meshgrid(
                grid.z_min + np.arange(grid.num_rows) * grid.resolution,
                grid.x_min + np.arange(grid.num_cols) * grid.resolution,
                indexing='ij')
        self._sample_points = bev_plane_points(x, z)  # Z x X x 3
        self._occlusion = OcclusionRays(grid, x, z, pon_rays=protocol == 'pon-convex')

    def render(self,
               inputs: CameraLabelInputs,
               cam_to_map: Optional[np.ndarray] = None,
               cam2img: Optional[np.ndarray] = None,
               image_width: Optional[float] = None) -> np.ndarray:
        """The label of ``inputs``' camera, or of a camera with another pose / K at the same place.

        Args:
            inputs: Map location, boxes and lidar of the keyframe, plus the camera's own pose and K.
            cam_to_map: Optional 4 x 4 camera -> map pose replacing ``inputs.cam_to_map`` (e.g. a
                virtually yawed camera: ``inputs.cam_to_map @ inv(R)`` for ``p_yawed = R p``).
            cam2img: Optional 3 x 3 K replacing ``inputs.cam2img``.
            image_width: Optional image width replacing ``inputs.image_width``.

        Returns:
            ``Z x X`` uint16 packed label.
        """
        return self.render_cameras(inputs, [inputs.cam_to_map if cam_to_map is None else cam_to_map],
                                   [inputs.cam2img if cam2img is None else cam2img],
                                   [inputs.image_width if image_width is None else image_width])[0]

    def render_cameras(self, inputs: CameraLabelInputs, cam_to_map: Sequence[np.ndarray], cam2img: Sequence[np.ndarray],
                       image_width: Sequence[float]) -> np.ndarray:
        """Labels of ``n`` cameras sharing one keyframe (``inputs``' location, boxes and lidar).

        The cameras are rasterised in one vectorised pass (numpy's per-call overhead, not arithmetic,
        dominates a single 196 x 200 label); ``inputs``' own pose and K are not used.

        Args:
            inputs: Location, boxes and lidar of the keyframe.
            cam_to_map: ``n`` 4 x 4 camera -> map poses.
            cam2img: ``n`` 3 x 3 intrinsics.
            image_width: ``n`` image widths.

        Returns:
            ``n x Z x X`` uint16 packed labels.
        """
        cam_to_map = np.asarray(cam_to_map, dtype=np.float64).reshape(-1, 4, 4)
        cam2img = np.asarray(cam2img, dtype=np.float64).reshape(-1, 3, 3)
        image_width = np.asarray(image_width, dtype=np.float64).reshape(-1)
        if inputs.location not in self.map_geometries:
            raise KeyError(f'no map geometry loaded for location {inputs.location!r}')
        geometry = self.map_geometries[inputs.location]
        # Only the camera-frame x and z of lidar points matter (rays live in the BEV plane).
        lidar_to_cam = np.linalg.inv(cam_to_map)
        if self.protocol == 'exact':
            # float32 (the sweep's own precision, ~1e-5 m here) halves the memory traffic of the
            # largest arrays of a keyframe; ray bins and depths are unaffected at this resolution.
            points = np.asarray(inputs.lidar_points, dtype=np.float32).reshape(-1, 3)
            if inputs.lidar_to_map is not None:
                lidar_to_cam = lidar_to_cam @ np.asarray(inputs.lidar_to_map, dtype=np.float64)
            lidar_to_cam = lidar_to_cam.astype(np.float32)
        else:
            points = np.asarray(inputs.lidar_points, dtype=np.float64).reshape(-1, 3)
            if inputs.lidar_to_map is not None:
                points = transform_points(inputs.lidar_to_map, points)  # via the map frame, as PON did
        # n x N camera-frame x and z (contiguous, for fast boolean indexing).
        points_t = np.ascontiguousarray(points.T)
        point_x = lidar_to_cam[:, 0, :3] @ points_t + lidar_to_cam[:, 0, 3:]
        point_z = lidar_to_cam[:, 2, :3] @ points_t + lidar_to_cam[:, 2, 3:]
        # 'pon-convex': PON's right-open test 0 <= u < W, evaluated as PON's script did.
        unseen = ~field_of_view_mask(
            cam2img[:, None, None],
            self._sample_points,
            image_width[:, None, None],
            right_open=self.protocol != 'exact')
        unseen |= self._occlusion.mask(point_x, point_z)
        if self.protocol == 'exact':
            packed = self._fill_exact(geometry, inputs, cam_to_map)
            return packed | (unseen.astype(np.uint16) << INVALID_BIT)
        labels = np.stack([self._fill_pon(geometry, inputs, pose) for pose in cam_to_map])
        return np.stack([
            encode_bev_label(label[:NUM_BEV_CLASSES], label[INVALID_BIT] | invalid)
            for label, invalid in zip(labels, unseen)
        ])

    def _bev_regions(self, cam_to_map: np.ndarray) -> np.ndarray:
        """``n x 4 x 2`` map-frame corners of each camera's BEV area."""
        grid = self.grid
        corners = np.array([[grid.x_min, grid.z_min, 1.0], [grid.x_max, grid.z_min, 1.0], [grid.x_max, grid.z_max, 1.0],
                            [grid.x_min, grid.z_max, 1.0]])
        planes = np.stack([bev_plane_affine(pose) for pose in cam_to_map])
        return np.einsum('nij,kj->nki', planes, corners)[:, :, :2]

    def _fill_exact(self, geometry: MapLayerGeometry, inputs: CameraLabelInputs, cam_to_map: np.ndarray) -> np.ndarray:
        """``n x Z x X`` packed exact labels (bit 14 so far: boxes of unmapped categories)."""
        num_cameras = len(cam_to_map)
        corners = self._bev_regions(cam_to_map).reshape(-1, 2)
        # Map polygons clipped to the cameras' area (with a margin): a polygon's winding number inside
        # the rectangle is unchanged, and large, finely sampled map polygons shrink to their local part.
        bounds = np.r_[corners.min(axis=0) - 1.0, corners.max(axis=0) + 1.0]
        vertices, lengths, holes, channels = [], [], [], []
        for channel, layer in enumerate(geometry.layers):
            layer_vertices, layer_lengths, layer_holes = layer.clipped_rings(bounds)
            vertices.append(layer_vertices)
            lengths.append(layer_lengths)
            holes.append(layer_holes)
            channels.append(np.full(len(layer_lengths), channel))
        footprints = np.asarray(inputs.box_footprints, dtype=np.float64).reshape(-1, 4, 2)
        vertices.append(footprints.reshape(-1, 2))
        lengths.append(np.full(len(footprints), 4))
        holes.append(np.zeros(len(footprints), dtype=bool))
        channels.append(np.asarray(inputs.box_channels, dtype=np.int64).reshape(-1))
        map_vertices = np.concatenate(vertices, axis=0)
        lengths, holes, channels = np.concatenate(lengths), np.concatenate(holes), np.concatenate(channels)
        # Every camera gets its own copy of the rings in its own cell coordinates.
        map_to_cell = np.linalg.inv(
            np.stack([bev_plane_affine(pose) for pose in cam_to_map]) @ self.grid.bev_to_camera_affine())
        cells = map_vertices @ map_to_cell[:, :2, :2].transpose(0, 2, 1) + map_to_cell[:, None, :2, 2]
        return fill_rings_exact(
            cells.reshape(-1, 2), np.tile(lengths, num_cameras), np.tile(channels, num_cameras),
            np.tile(holes, num_cameras), self.grid.shape, np.repeat(np.arange(num_cameras), len(lengths)), num_cameras)

    def _fill_pon(self, geometry: MapLayerGeometry, inputs: CameraLabelInputs, cam_to_map: np.ndarray) -> np.ndarray:
        # Same operations in the same order as PON's script (shapely affine maps, np.dot for boxes), so
        # that rounding to whole cells gives the same vertices.
        grid = self.grid
        plane = bev_plane_affine(cam_to_map)
        map_to_bev = np.linalg.inv(plane)
        origin = np.array([grid.x_min, grid.z_min])
        masks = np.zeros((NUM_BEV_CLASSES + 1, ) + grid.shape, dtype=np.uint8)
        region = _affine(box(grid.x_min, grid.z_min, grid.x_max, grid.z_max), plane)
        for channel, layer in enumerate(geometry.layers):
            for index in layer.query(region):
                clipped = _affine(layer.polygons[index].intersection(region), map_to_bev)
                for part in getattr(clipped, 'geoms', [clipped]):
                    if part.geom_type != 'Polygon' or part.is_empty:
                        continue
                    fill_convex_pon(masks[channel], (np.asarray(part.exterior.coords) - origin) / grid.resolution, 1)
                    for interior in part.interiors:
                        fill_convex_pon(masks[channel], (np.asarray(interior.coords) - origin) / grid.resolution, 0)
        for footprint, channel in zip(
                np.asarray(inputs.box_footprints).reshape(-1, 4, 2),
                np.asarray(inputs.box_channels).reshape(-1)):
            bev = np.dot(map_to_bev[:2, :2], footprint.T).T + map_to_bev[:2, 2]
            fill_convex_pon(masks[int(channel)], (bev - origin) / grid.resolution, 1)
        return masks.astype(bool)


def _affine(geometry, matrix: np.ndarray):
    """Apply the 2-D part of a 3 x 3 affine to a shapely geometry."""
    a, b, x_offset, c, d, y_offset = np.asarray(matrix).flatten()[:6]
    return affine_transform(geometry, [a, b, c, d, x_offset, y_offset])


def transform_points(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a 4 x 4 rigid transform to ``N x 3`` points."""
    matrix = np.asarray(matrix, dtype=np.float64)
    return np.asarray(points, dtype=np.float64) @ matrix[:3, :3].T + matrix[:3, 3]
