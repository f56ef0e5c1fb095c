"""Analysis: what the measuring tools (speed, complexity, loss gradients) share."""
from .loss_gradients import (loss_gradient_norms, mean_over_batches, trained_parameters,
                             unlabeled_gradient_under_autocast)
from .measurement import (NUSCENES_CAM_FRONT_K, NUSCENES_IMAGE_SIZE, build_config_model, config_input_size,
                          measure_or_exit, scaled_cam_front_intrinsics)

__all__ = [
    'NUSCENES_CAM_FRONT_K', 'NUSCENES_IMAGE_SIZE', 'build_config_model', 'config_input_size', 'measure_or_exit',
    'scaled_cam_front_intrinsics', 'loss_gradient_norms', 'mean_over_batches', 'trained_parameters',
    'unlabeled_gradient_under_autocast'
]
