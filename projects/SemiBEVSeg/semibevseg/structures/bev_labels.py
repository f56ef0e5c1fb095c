"""The PON label protocol: 14 class bits plus one invalid bit per cell, stored as a uint16 PNG."""
from typing import Tuple

import numpy as np

BEV_CLASSES: Tuple[str,
                   ...] = ('drivable_area', 'ped_crossing', 'walkway', 'carpark_area', 'car', 'truck', 'bus', 'trailer',
                           'construction_vehicle', 'pedestrian', 'motorcycle', 'bicycle', 'traffic_cone', 'barrier')
NUM_BEV_CLASSES = len(BEV_CLASSES)
MAP_LAYERS: Tuple[str, ...] = BEV_CLASSES[:4]
BOX_CLASSES: Tuple[str, ...] = BEV_CLASSES[4:]
INVALID_BIT = 14

# nuScenes positive rate per class (PON), used to initialise the classifier bias.
BEV_CLASS_PRIORS: Tuple[float, ...] = (0.44679, 0.02407, 0.14491, 0.02994, 0.02086, 0.00477, 0.00156, 0.00189, 0.00084,
                                       0.00119, 0.00019, 0.00012, 0.00031, 0.00176)


def encode_bev_label(labels: np.ndarray, invalid: np.ndarray) -> np.ndarray:
    """Pack per-class masks and the invalid mask into one uint16 map.

    Args:
        labels: ``C x Z x X`` boolean masks, ``C = 14`` in :data:`BEV_CLASSES` order.
        invalid: ``Z x X`` boolean mask of cells that carry no supervision.

    Returns:
        ``Z x X`` uint16 array; bit ``c`` is class ``c``, bit 14 is invalid.
    """
    labels = np.asarray(labels, dtype=bool)
    if labels.ndim != 3 or labels.shape[0] != NUM_BEV_CLASSES or labels.shape[1:] != np.shape(invalid):
        raise ValueError(f'expected labels {NUM_BEV_CLASSES} x Z x X and invalid Z x X, got '
                         f'{labels.shape} and {np.shape(invalid)}')
    weights = (1 << np.arange(NUM_BEV_CLASSES, dtype=np.uint16)).reshape(-1, 1, 1)
    packed = (labels.astype(np.uint16) * weights).sum(axis=0, dtype=np.uint16)
    return packed | (np.asarray(invalid, dtype=np.uint16) << INVALID_BIT)


def decode_bev_label(packed: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Unpack a uint16 label map.

    Args:
        packed: ``Z x X`` integer map as written by :func:`encode_bev_label`.

    Returns:
        ``(labels, valid)``: ``C x Z x X`` boolean class masks and ``Z x X`` boolean validity.
    """
    packed = np.asarray(packed)
    if packed.ndim != 2 or not np.issubdtype(packed.dtype, np.integer):
        raise ValueError(f'a BEV label must be a 2-D integer map, got {packed.dtype} {packed.shape}')
    bits = np.arange(NUM_BEV_CLASSES, dtype=np.uint16).reshape(-1, 1, 1)
    labels = ((packed.astype(np.uint16)[None] >> bits) & 1).astype(bool)
    valid = ((packed.astype(np.uint16) >> INVALID_BIT) & 1) == 0
    return labels, valid
