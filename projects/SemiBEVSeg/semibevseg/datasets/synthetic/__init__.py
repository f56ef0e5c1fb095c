"""A synthetic nuScenes-format world: the project's embedded default data and the base of its tests.

``generate_synthetic_world`` writes a dataroot (13 tables, map expansion, semantic priors, six rendered
cameras, LIDAR_TOP sweeps, a scene split) that the unmodified nuscenes-devkit loads.
"""
from .catalog import (BOX_SIZES, DETECTION_CLASS_COLOURS, GROUND_COLOURS, GROUND_LAYERS, LOCATIONS,
                      UNMAPPED_CATEGORY_COLOURS, box_colour)
from .generate import (DEFAULT_RENDER_SCALE, DEFAULT_SAMPLES_PER_SCENE, DEFAULT_SCENES, SPLIT_FILENAME,
                       generate_synthetic_world, scene_split)
from .layout import WorldLayout, build_layout
from .world import SyntheticWorld, WorldConfig

__all__ = [
    'BOX_SIZES', 'DETECTION_CLASS_COLOURS', 'GROUND_COLOURS', 'GROUND_LAYERS', 'LOCATIONS', 'UNMAPPED_CATEGORY_COLOURS',
    'box_colour', 'DEFAULT_RENDER_SCALE', 'DEFAULT_SAMPLES_PER_SCENE', 'DEFAULT_SCENES', 'SPLIT_FILENAME',
    'generate_synthetic_world', 'scene_split', 'WorldLayout', 'build_layout', 'SyntheticWorld', 'WorldConfig'
]
