from .conjoint_rotation import ConjointRotation, rescale_homography, rotate_bev_label, warp_image_by_yaw
from .load_bev_image import LoadBEVImage, check_encoded_image
from .load_bev_label import LoadBEVLabel, read_bev_label
from .pack_bev_seg_inputs import PackBEVSegInputs

__all__ = [
    'ConjointRotation', 'rescale_homography', 'rotate_bev_label', 'warp_image_by_yaw', 'LoadBEVImage', 'LoadBEVLabel',
    'PackBEVSegInputs', 'check_encoded_image', 'read_bev_label'
]
