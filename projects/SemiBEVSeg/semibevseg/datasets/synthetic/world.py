"""The whole synthetic world as plain data: locations, scenes, logs, calibrations and file names.

Everything here is a pure function of ``(num_scenes, samples_per_scene, seed)``, so a worker process can
rebuild exactly what the parent built.
"""
from dataclasses import dataclass
from typing import Dict, List, Tuple

import numpy as np

from .catalog import LOCATIONS, box_colour
from .ground import GroundRaster
from .layout import WorldLayout, build_layout
from .raycast import Box, box_from_pose
from .sensors import CAMERA_CHANNELS, LIDAR_CHANNEL, Calibration, log_calibrations, rotation_z, transform
from .traffic import KEYFRAME_INTERVAL_S, SceneSpec, build_scene

FIRST_TIMESTAMP_US = 1_533_000_000_000_000
SCENE_SPACING_US = 3_600_000_000


@dataclass
class WorldConfig:
    """What a world is built from."""

    num_scenes: int
    samples_per_scene: int
    seed: int

    def __post_init__(self) -> None:
        if self.num_scenes < 1:
            raise ValueError(f'num_scenes must be at least 1, got {self.num_scenes}')
        if self.samples_per_scene < 2:
            raise ValueError(f'samples_per_scene must be at least 2, got {self.samples_per_scene}')


class SyntheticWorld:
    """Layouts, ground rasters, scenes and log calibrations of one configuration.

    Args:
        config: Number of scenes, keyframes per scene and seed.
    """

    def __init__(self, config: WorldConfig) -> None:
        self.config = config
        self.seed = config.seed
        self.locations = [scene_location(i) for i in range(config.num_scenes)]
        self.layouts: Dict[str, WorldLayout] = {
            loc: build_layout(loc, config.seed)
            for loc in dict.fromkeys(self.locations)
        }
        self.grounds: Dict[str, GroundRaster] = {loc: GroundRaster(layout) for loc, layout in self.layouts.items()}
        self.scenes: List[SceneSpec] = []
        self.calibrations: List[List[Calibration]] = []
        for index, location in enumerate(self.locations):
            rng = np.random.default_rng([config.seed, index, 202])
            self.calibrations.append(log_calibrations(rng))
            self.scenes.append(build_scene(index, self.layouts[location], config.samples_per_scene, rng))

    def log_name(self, scene_index: int) -> str:
        """nuScenes-style log name of the scene's log (one log per scene)."""
        return f'synthetic-{self.seed}-{scene_index:04d}'

    def scene_name(self, scene_index: int) -> str:
        """Scene name, as used in the split file."""
        return f'synthetic-{scene_index:04d}'

    def timestamp(self, scene_index: int, keyframe: int) -> int:
        """Microsecond timestamp of a keyframe (all sensors of a keyframe share it)."""
        return FIRST_TIMESTAMP_US + scene_index * SCENE_SPACING_US + int(round(keyframe * KEYFRAME_INTERVAL_S * 1e6))

    def filename(self, scene_index: int, keyframe: int, channel: str) -> str:
        """Dataroot-relative file of a keyframe's sensor data."""
        extension = 'pcd.bin' if channel == LIDAR_CHANNEL else 'jpg'
        stamp = self.timestamp(scene_index, keyframe)
        return f'samples/{channel}/{self.log_name(scene_index)}__{channel}__{stamp}.{extension}'

    def ego_to_map(self, scene_index: int, keyframe: int) -> np.ndarray:
        """4 x 4 ego pose (ego on the ground, heading only)."""
        scene = self.scenes[scene_index]
        x, y = scene.ego_xy[keyframe]
        return transform(rotation_z(scene.ego_yaw[keyframe]), np.array([x, y, 0.0]))

    def boxes_at(self, scene_index: int, keyframe: int) -> Tuple[List[int], List[Box], List[Tuple[int, int, int]]]:
        """Indices, map-frame boxes and colours of the scene's objects present at a keyframe."""
        indices, boxes, colours = [], [], []
        for index, obj in enumerate(self.scenes[scene_index].objects):
            if obj.present[keyframe]:
                indices.append(index)
                boxes.append(box_from_pose(obj.xy[keyframe], float(obj.yaw[keyframe]), obj.size))
                colours.append(box_colour(obj.category))
        return indices, boxes, colours


def scene_location(scene_index: int) -> str:
    """Scenes cycle through the four nuScenes map names."""
    return LOCATIONS[scene_index % len(LOCATIONS)]


def sensor_channels() -> Tuple[str, ...]:
    """All channels in table order: six cameras, then the lidar."""
    return CAMERA_CHANNELS + (LIDAR_CHANNEL, )
