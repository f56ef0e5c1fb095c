from .bev_label_renderer import (LABEL_PROTOCOLS, BEVLabelRenderer, CameraLabelInputs, OcclusionRays, bev_plane_affine,
                                 transform_points)
from .labeled_splits import label_ratio_name, labeled_keyframes, split_labeled
from .map_layers import LayerPolygons, MapLayerGeometry, map_expansion_path
from .nuscenes_converter import LABEL_DIR_NAME, camera_label_inputs, convert_nuscenes, info_file_path, write_png_atomic
from .nuscenes_inputs import (box_bottom_footprints, check_nuscenes_dataroot, load_lidar_points, load_scene_split,
                              quaternions_to_matrices)
from .png_writer import encode_uint16_png
from .polygon_fill import fill_convex_pon, fill_rings_exact

__all__ = [
    'LABEL_PROTOCOLS', 'BEVLabelRenderer', 'CameraLabelInputs', 'bev_plane_affine', 'OcclusionRays', 'transform_points',
    'label_ratio_name', 'labeled_keyframes', 'split_labeled', 'LayerPolygons', 'MapLayerGeometry', 'map_expansion_path',
    'LABEL_DIR_NAME', 'camera_label_inputs', 'convert_nuscenes', 'info_file_path', 'write_png_atomic',
    'encode_uint16_png', 'box_bottom_footprints', 'check_nuscenes_dataroot', 'load_lidar_points', 'load_scene_split',
    'quaternions_to_matrices', 'fill_convex_pon', 'fill_rings_exact'
]
