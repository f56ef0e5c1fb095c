"""A LIDAR_TOP keyframe sweep ray-cast against the same ground and boxes the cameras see.

A 32-beam spinning lidar like nuScenes' Velodyne HDL-32E: elevations -30.67 to +10.67 deg, 1084 azimuth
steps, 80 m range. Returns are exact (no noise) so that every point lies on the ground or on a box.
Each box is only tested against the azimuth columns its corners span.
"""
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .ground import GroundRaster
from .raycast import Box, ray_box, ray_ground

NUM_BEAMS = 32
NUM_AZIMUTHS = 1084
ELEVATION_RANGE_DEG = (-30.67, 10.67)
MAX_RANGE_M = 80.0
BOX_INTENSITY = 24.0

_elevation = np.deg2rad(np.linspace(*ELEVATION_RANGE_DEG, NUM_BEAMS))
_azimuth = np.arange(NUM_AZIMUTHS) * (2 * np.pi / NUM_AZIMUTHS)
# Sensor-frame unit directions, NUM_BEAMS x NUM_AZIMUTHS x 3 (x right, y forward, z up).
SENSOR_DIRECTIONS = np.stack([
    np.cos(_elevation)[:, None] * np.cos(_azimuth)[None, :],
    np.cos(_elevation)[:, None] * np.sin(_azimuth)[None, :],
    np.broadcast_to(np.sin(_elevation)[:, None], (NUM_BEAMS, NUM_AZIMUTHS))
],
                             axis=-1)


@dataclass
class LidarSweep:
    """One sweep.

    Attributes:
        points: ``N x 5`` float32 (x, y, z, intensity, ring) in the sensor frame, nuScenes ``.pcd.bin`` layout.
        box_points: ``B`` number of returns on each box.
        box_rays: ``B`` number of rays that would meet each box if nothing were in front of it.
    """

    points: np.ndarray
    box_points: np.ndarray
    box_rays: np.ndarray


def _azimuth_columns(box_sensor: Box) -> np.ndarray:
    corners = box_sensor.corners()[:, :2]
    centre_angle = np.arctan2(box_sensor.centre[1], box_sensor.centre[0])
    relative = np.angle(np.exp(1j * (np.arctan2(corners[:, 1], corners[:, 0]) - centre_angle)))
    step = 2 * np.pi / NUM_AZIMUTHS
    first = int(np.floor((centre_angle + relative.min()) / step)) - 1
    last = int(np.ceil((centre_angle + relative.max()) / step)) + 1
    return np.arange(first, last + 1) % NUM_AZIMUTHS


def cast_sweep(lidar_to_map: np.ndarray, ground: GroundRaster, boxes: Sequence[Box]) -> LidarSweep:
    """Ray-cast one sweep.

    Args:
        lidar_to_map: 4 x 4 transform of sensor-frame points into the map frame.
        ground: Surface raster (lidar intensity of the ground by surface type).
        boxes: Map-frame boxes.
    """
    rotation, origin = lidar_to_map[:3, :3], lidar_to_map[:3, 3]
    map_directions = SENSOR_DIRECTIONS.reshape(-1, 3) @ rotation.T
    rng = ray_ground(origin, map_directions).reshape(NUM_BEAMS, NUM_AZIMUTHS)
    owner = np.full((NUM_BEAMS, NUM_AZIMUTHS), -1, dtype=np.int64)
    box_rays = np.zeros(len(boxes), dtype=np.int64)
    for index, box in enumerate(boxes):
        box_sensor = Box((box.centre - origin) @ rotation, rotation.T @ box.axes, box.half_extents)
        if np.linalg.norm(box_sensor.centre[:2]) - np.linalg.norm(box.half_extents[:2]) > MAX_RANGE_M:
            continue
        columns = _azimuth_columns(box_sensor)
        directions = SENSOR_DIRECTIONS[:, columns].reshape(-1, 3)
        t_enter, _, _ = ray_box(np.zeros(3), directions, box_sensor)
        t_enter = t_enter.reshape(NUM_BEAMS, len(columns))
        reachable = t_enter <= MAX_RANGE_M
        box_rays[index] = int(reachable.sum())
        window = rng[:, columns]
        nearer = reachable & (t_enter < window)
        window[nearer] = t_enter[nearer]
        rng[:, columns] = window
        owner_window = owner[:, columns]
        owner_window[nearer] = index
        owner[:, columns] = owner_window
    valid = rng <= MAX_RANGE_M
    beam, column = np.nonzero(valid.T)[::-1]  # azimuth-major order, like a spinning sensor
    distance = rng[beam, column]
    points_sensor = SENSOR_DIRECTIONS[beam, column] * distance[:, None]
    hit_owner = owner[beam, column]
    intensity = np.full(len(distance), BOX_INTENSITY)
    on_ground = hit_owner < 0
    ground_map = origin + points_sensor[on_ground] @ rotation.T
    intensity[on_ground] = ground.intensities[ground.lookup(ground_map[:, 0], ground_map[:, 1])]
    points = np.concatenate([points_sensor, intensity[:, None], beam[:, None].astype(np.float64)], axis=1)
    box_points = np.bincount(hit_owner[~on_ground], minlength=len(boxes))
    return LidarSweep(points.astype(np.float32), box_points, box_rays)
