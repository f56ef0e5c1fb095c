"""What the speed and complexity tools measure a model on: the model of a config and nuScenes-like inputs.

``tools/analysis_tools/benchmark.py`` (images per second) and ``get_flops.py`` (FLOPs and parameters) both
build a config's model, feed it images of the config's test input size, and give every image the nuScenes
``CAM_FRONT`` intrinsics scaled to that size (no dataset needed).
"""
import os.path as osp
import sys
from typing import Any, Callable, Dict, Optional, Tuple

import numpy as np

# nuScenes CAM_FRONT intrinsics of the full 1600 x 900 image.
NUSCENES_CAM_FRONT_K = np.array([[1266.42, 0.0, 816.27], [0.0, 1266.42, 491.51], [0.0, 0.0, 1.0]])
NUSCENES_IMAGE_SIZE = (1600, 900)  # (W, H)


def config_input_size(cfg: Any) -> Tuple[int, int]:
    """``(W, H)`` of the test pipeline's ``Resize3D`` (every input of a config has this size).

    Raises:
        ValueError: the test pipeline resizes to no fixed scale.
    """
    for step in cfg.test_dataloader.dataset.pipeline:
        if step['type'] in ('Resize3D', 'Resize') and 'scale' in step:
            return tuple(int(v) for v in step['scale'])
    raise ValueError('the config\'s test pipeline has no Resize3D with a fixed scale')


def scaled_cam_front_intrinsics(width: int, height: int) -> np.ndarray:
    """:data:`NUSCENES_CAM_FRONT_K` for the full image resized to ``width x height``."""
    from ..structures import scale_intrinsics
    return scale_intrinsics(NUSCENES_CAM_FRONT_K, width / NUSCENES_IMAGE_SIZE[0], height / NUSCENES_IMAGE_SIZE[1])


def measure_or_exit(tool: str, measure: Callable[[], Dict]) -> Dict:
    """``measure()``'s result, or exit with ``<tool>: error: <message>`` on a bad input.

    The errors a missing config or checkpoint, a wrong option value or an unknown config key raise
    (``FileNotFoundError``, ``ValueError``, ``KeyError``) name what is wrong; a measuring tool shows that one
    line instead of a traceback. Anything else is a bug and keeps its traceback.
    """
    try:
        return measure()
    except (FileNotFoundError, ValueError, KeyError) as error:
        sys.exit(f'{tool}: error: {error.args[0] if error.args else error}')


def build_config_model(config: str,
                       checkpoint: Optional[str] = None,
                       device: str = 'cpu',
                       cfg_options: Optional[Dict] = None) -> Tuple[Any, Any]:
    """The loaded config and its model in eval mode on ``device``, with ``checkpoint``'s weights if given.

    ``cfg_options`` are parsed ``--cfg-options`` (``{'a.b': value}``), merged as ``tools/train.py`` does.

    Raises:
        FileNotFoundError: ``config`` or ``checkpoint`` does not exist.
    """
    from mmdet3d.registry import MODELS
    from mmengine.registry import init_default_scope
    from mmengine.runner import load_checkpoint

    from ..engine import load_config

    cfg = load_config(config, cfg_options)
    init_default_scope(cfg.get('default_scope', 'mmdet3d'))
    model = MODELS.build(cfg.model)
    if checkpoint:
        if not osp.isfile(checkpoint):
            raise FileNotFoundError(f'checkpoint file not found: {checkpoint!r}')
        load_checkpoint(model, checkpoint, map_location='cpu', strict=True, logger='silent')
    return cfg, model.to(device).eval()
