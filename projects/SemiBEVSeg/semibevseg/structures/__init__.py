from .bev_grid import BEVGrid, flip_bev
from .bev_labels import (BEV_CLASS_PRIORS, BEV_CLASSES, BOX_CLASSES, INVALID_BIT, MAP_LAYERS, NUM_BEV_CLASSES,
                         decode_bev_label, encode_bev_label)
from .bev_rotation import bev_rotation_matrix, bev_rotation_sources, rotate_bev_label, warp_bev_maps
from .camera_geometry import (check_intrinsics, feature_centre_pixel, flip_intrinsics, pixel_to_feature,
                              scale_intrinsics, yaw_homography, yaw_rotation)
from .cv2_pixels import CONTINUOUS_TO_CV2, homography_to_cv2
from .pinhole_projection import bev_plane_points, field_of_view_mask, project_to_image

__all__ = [
    'BEVGrid', 'flip_bev', 'check_intrinsics', 'feature_centre_pixel', 'flip_intrinsics', 'pixel_to_feature',
    'scale_intrinsics', 'yaw_homography', 'yaw_rotation', 'bev_plane_points', 'field_of_view_mask', 'project_to_image',
    'bev_rotation_matrix', 'bev_rotation_sources', 'rotate_bev_label', 'warp_bev_maps', 'CONTINUOUS_TO_CV2',
    'homography_to_cv2', 'BEV_CLASSES', 'BEV_CLASS_PRIORS', 'BOX_CLASSES', 'MAP_LAYERS', 'INVALID_BIT',
    'NUM_BEV_CLASSES', 'decode_bev_label', 'encode_bev_label'
]
