"""The sensor rig: six nuScenes-like cameras and a LIDAR_TOP, with a small calibration change per log.

Frames: ego x forward, y left, z up (nuScenes); camera x right, y down, z forward; lidar x right, y
forward, z up (nuScenes' LIDAR_TOP is yawed -90 deg in the ego frame). Mounts and intrinsics are close to
the published nuScenes calibrations, including CAM_BACK's wider lens (fx about 800; the others about 1260).
"""
from dataclasses import dataclass
from typing import Dict, List, Tuple

import numpy as np

IMAGE_WIDTH, IMAGE_HEIGHT = 1600, 900

# channel: (translation in the ego frame, yaw in degrees, focal length in pixels)
CAMERA_MOUNTS: Dict[str, Tuple[Tuple[float, float, float], float, float]] = {
    'CAM_FRONT': ((1.70, 0.016, 1.51), 0.0, 1266.4),
    'CAM_FRONT_RIGHT': ((1.55, -0.49, 1.50), -55.0, 1260.5),
    'CAM_FRONT_LEFT': ((1.52, 0.49, 1.51), 55.0, 1272.6),
    'CAM_BACK': ((0.03, 0.0, 1.58), 180.0, 809.2),
    'CAM_BACK_LEFT': ((1.04, 0.48, 1.56), 110.0, 1256.7),
    'CAM_BACK_RIGHT': ((1.03, -0.48, 1.56), -110.0, 1259.3),
}
CAMERA_CHANNELS: Tuple[str, ...] = tuple(CAMERA_MOUNTS)
LIDAR_CHANNEL = 'LIDAR_TOP'
LIDAR_TRANSLATION = (0.943, 0.0, 1.841)
LIDAR_YAW_DEG = -90.0

# Camera z axis forward, x right, y down expressed in the ego frame for a camera looking along ego x.
_CAMERA_BASE = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def rotation_z(angle: float) -> np.ndarray:
    """Rotation by ``angle`` radians about the z axis (counter-clockwise seen from above)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """4 x 4 homogeneous transform from a 3 x 3 rotation and a translation."""
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = translation
    return matrix


@dataclass
class Calibration:
    """One sensor's calibration in a log.

    Attributes:
        channel: nuScenes channel name.
        sensor_to_ego: 4 x 4 transform of sensor-frame points into the ego frame.
        intrinsics: 3 x 3 K for cameras (continuous pixel convention), ``None`` for the lidar.
    """

    channel: str
    sensor_to_ego: np.ndarray
    intrinsics: np.ndarray = None

    @property
    def is_camera(self) -> bool:
        """Whether this is one of the six cameras."""
        return self.intrinsics is not None


def log_calibrations(rng: np.random.Generator) -> List[Calibration]:
    """The rig of one log: the nominal mounts with a small random perturbation.

    Perturbations: translation +-2 cm, yaw +-0.5 deg, pitch +-0.8 deg, roll +-0.3 deg, focal +-0.5 %,
    principal point near nuScenes' (about 815, 490) +-10 px.

    Returns:
        Six camera calibrations in :data:`CAMERA_CHANNELS` order, then the lidar.
    """
    calibrations = []
    for channel, (translation, yaw_deg, focal) in CAMERA_MOUNTS.items():
        yaw = np.deg2rad(yaw_deg + rng.uniform(-0.5, 0.5))
        pitch, roll = np.deg2rad(rng.uniform(-0.8, 0.8)), np.deg2rad(rng.uniform(-0.3, 0.3))
        # Pitch tilts the optical axis about the camera x axis, roll spins about the optical (z) axis.
        rotation = rotation_z(yaw) @ _CAMERA_BASE @ _rotation_x(pitch) @ rotation_z(roll)
        offset = np.asarray(translation) + rng.uniform(-0.02, 0.02, size=3)
        fx = focal * (1.0 + rng.uniform(-0.005, 0.005))
        fy = fx * (1.0 + rng.uniform(-0.001, 0.001))
        cx, cy = 815.0 + rng.uniform(-10, 10), 490.0 + rng.uniform(-10, 10)
        intrinsics = np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        calibrations.append(Calibration(channel, transform(rotation, offset), intrinsics))
    lidar_rotation = rotation_z(np.deg2rad(LIDAR_YAW_DEG))
    calibrations.append(Calibration(LIDAR_CHANNEL, transform(lidar_rotation, np.asarray(LIDAR_TRANSLATION))))
    return calibrations
