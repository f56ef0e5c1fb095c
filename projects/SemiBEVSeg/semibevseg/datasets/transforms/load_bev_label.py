"""Load a converted BEV label (uint16 PNG) into per-class masks and a validity mask."""
from typing import Dict, Optional

import cv2
import numpy as np
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS
from mmengine.fileio import get

from ...structures import INVALID_BIT, BEVGrid, decode_bev_label


def read_bev_label(path: str, grid: BEVGrid = BEVGrid(), backend_args: Optional[dict] = None) -> np.ndarray:
    """Read and check one label PNG.

    Args:
        path: Label file.
        grid: The grid the label must have been rendered on.
        backend_args: mmengine file backend arguments.

    Returns:
        ``Z x X`` uint16 packed label.

    Raises:
        FileNotFoundError / ValueError naming ``path`` for a missing, undecodable, 8-bit, multi-channel,
        wrongly sized label, or one with bits above the invalid bit set.
    """
    try:
        data = get(path, backend_args=backend_args)
    except FileNotFoundError as error:
        raise FileNotFoundError(f'BEV label file not found: {path}') from error
    packed = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if packed is None:
        raise ValueError(f'BEV label file {path} is not a readable PNG')
    if packed.dtype != np.uint16:
        raise ValueError(f'BEV label file {path} has dtype {packed.dtype}, expected a 16-bit (uint16) PNG')
    if packed.shape != grid.shape:
        raise ValueError(f'BEV label file {path} has shape {packed.shape}, expected {grid.shape} '
                         f'(single channel, Z x X of the BEV grid)')
    if np.any(packed >> (INVALID_BIT + 1)):
        raise ValueError(f'BEV label file {path} uses bits above bit {INVALID_BIT}: not a 15-bit BEV label')
    return packed


@TRANSFORMS.register_module()
class LoadBEVLabel(BaseTransform):
    """Add ``gt_bev_seg`` (C x Z x X bool) and ``gt_bev_valid`` (Z x X bool) for labeled samples.

    Unlabeled samples (``is_labeled`` False) pass through untouched, so one pipeline serves both and an
    unlabeled sample never opens a label file.

    Args:
        bev_grid: ``BEVGrid`` keyword arguments the label files must match.
        backend_args: mmengine file backend arguments.
    """

    def __init__(self, bev_grid: Optional[Dict[str, float]] = None, backend_args: Optional[dict] = None) -> None:
        self.grid = BEVGrid(**(bev_grid or {}))
        self.backend_args = backend_args

    def transform(self, results: dict) -> dict:
        if not results.get('is_labeled', True):
            return results
        labels, valid = decode_bev_label(read_bev_label(results['label_path'], self.grid, self.backend_args))
        results['gt_bev_seg'] = labels
        results['gt_bev_valid'] = valid
        return results

    def __repr__(self) -> str:
        return f'{self.__class__.__name__}(bev_grid={self.grid.to_dict()})'
