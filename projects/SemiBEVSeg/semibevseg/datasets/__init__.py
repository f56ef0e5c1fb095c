from .bev_palette import BEV_PALETTE
from .converters import (BEVLabelRenderer, CameraLabelInputs, MapLayerGeometry, camera_label_inputs, convert_nuscenes,
                         split_labeled)
from .labeled_unlabeled_dataset import LabeledUnlabeledDataset
from .nuscenes_bevseg_dataset import NuScenesBEVSegDataset
from .synthetic import DEFAULT_SAMPLES_PER_SCENE, DEFAULT_SCENES, SyntheticWorld, WorldConfig, generate_synthetic_world
from .transforms import *  # noqa: F401,F403
from .transforms import __all__ as _transforms_all

__all__ = [
    'BEV_PALETTE', 'BEVLabelRenderer', 'CameraLabelInputs', 'MapLayerGeometry', 'camera_label_inputs',
    'convert_nuscenes', 'split_labeled', 'LabeledUnlabeledDataset', 'NuScenesBEVSegDataset',
    'DEFAULT_SAMPLES_PER_SCENE', 'DEFAULT_SCENES', 'SyntheticWorld', 'WorldConfig', 'generate_synthetic_world'
]
__all__ += list(_transforms_all)
