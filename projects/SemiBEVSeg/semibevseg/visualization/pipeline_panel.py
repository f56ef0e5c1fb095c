"""One picture of what a training pipeline produced: the image the network gets beside its BEV label."""
from typing import Optional, Sequence, Tuple

import cv2
import numpy as np

from ..datasets.bev_palette import BEV_PALETTE
from ..structures import BEV_CLASSES
from .bev_drawing import bev_to_display, colorize_bev

PANEL_HEIGHT = 392  # two screen pixels per BEV row


def legend_strip(class_names: Sequence[str], palette: Sequence[Tuple[int, int, int]], width: int) -> np.ndarray:
    """A white strip with one colour swatch and name per class, ``h x width x 3`` RGB."""
    columns, row_height = 7, 22
    rows = (len(class_names) + columns - 1) // columns
    strip = np.full((rows * row_height + 6, width, 3), 255, dtype=np.uint8)
    cell = max(1, width // columns)
    for index, (name, colour) in enumerate(zip(class_names, palette)):
        x, y = (index % columns) * cell + 6, (index // columns) * row_height + 6
        cv2.rectangle(strip, (x, y), (x + 14, y + 14), tuple(int(c) for c in colour), -1)
        cv2.putText(strip, name, (x + 18, y + 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return strip


def draw_pipeline_panel(image: np.ndarray,
                        labels: Optional[np.ndarray] = None,
                        valid: Optional[np.ndarray] = None,
                        title: str = '',
                        class_names: Sequence[str] = BEV_CLASSES,
                        palette: Sequence[Tuple[int, int, int]] = BEV_PALETTE) -> np.ndarray:
    """Image | BEV label (invalid black) | validity mask, with a title line and a legend.

    Args:
        image: ``H x W x 3`` uint8 RGB image as the pipeline produced it (resized, rotated, ...).
        labels: ``C x Z x X`` label, or None for an unlabeled sample (then only the image is drawn).
        valid: ``Z x X`` (or ``1 x Z x X``) validity mask of the label.
        title: Text above the panel.
        class_names: Channel names for the legend.
        palette: One RGB colour per channel.

    Returns:
        ``H' x W' x 3`` uint8 RGB panel; BEV maps camera at the bottom (:func:`bev_to_display`).
    """
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f'draw_pipeline_panel expects an H x W x 3 uint8 image, got {image.dtype} {image.shape}')
    image = cv2.resize(
        image, (max(1, round(image.shape[1] * PANEL_HEIGHT / image.shape[0])), PANEL_HEIGHT),
        interpolation=cv2.INTER_AREA)
    parts = [image]
    if labels is not None:
        labels = np.asarray(labels).astype(bool)
        valid = np.ones(labels.shape[1:], bool) if valid is None else np.asarray(valid).astype(bool).reshape(
            labels.shape[1:])
        width = round(labels.shape[2] * PANEL_HEIGHT / labels.shape[1])

        def enlarge(bev: np.ndarray) -> np.ndarray:
            return cv2.resize(bev_to_display(bev), (width, PANEL_HEIGHT), interpolation=cv2.INTER_NEAREST)

        gap = np.full((PANEL_HEIGHT, 8, 3), 255, dtype=np.uint8)
        mask = np.repeat((valid * 255).astype(np.uint8)[..., None], 3, axis=2)
        parts += [gap, enlarge(colorize_bev(labels, valid, palette)), gap, enlarge(mask)]
    body = np.concatenate(parts, axis=1)
    header = np.full((28, body.shape[1], 3), 255, dtype=np.uint8)
    cv2.putText(header, title, (6, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    rows = [header, body]
    if labels is not None:
        rows.append(legend_strip(class_names, palette, body.shape[1]))
    return np.concatenate(rows, axis=0)
