"""Drawing helpers for BEV maps: class colouring, display orientation and the camera / GT / prediction panel.

Display convention: a BEV map is shown as seen from above with the camera at the bottom centre, i.e. the
grid's row 0 (nearest, ``z = z_min``) at the bottom of the picture and column 0 (leftmost, ``x = x_min``)
on the left. :func:`bev_to_display` is the one place that flips rows for display.
"""
from typing import Dict, Optional, Sequence, Tuple

import numpy as np
import torch
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..datasets.bev_palette import BEV_PALETTE
from ..structures import BEV_CLASSES

Colour = Tuple[int, int, int]
INVALID_COLOUR: Colour = (0, 0, 0)
EMPTY_COLOUR: Colour = (235, 235, 235)


def _as_numpy(array) -> np.ndarray:
    if isinstance(array, torch.Tensor):
        return array.detach().cpu().numpy()
    return np.asarray(array)


def colorize_bev(labels,
                 valid=None,
                 palette: Sequence[Colour] = BEV_PALETTE,
                 empty_colour: Colour = EMPTY_COLOUR,
                 invalid_colour: Colour = INVALID_COLOUR) -> np.ndarray:
    """Paint a multi-label BEV map in the project palette, in grid orientation.

    Classes are painted in channel order, so objects (channels 4-13) lie over the map layers (0-3) they
    stand on; cells where ``valid`` is False are painted ``invalid_colour`` (black) whatever they hold.

    Args:
        labels: ``C x Z x X`` boolean (or 0/1) array or tensor.
        valid: Optional ``Z x X`` (or ``1 x Z x X``) validity mask.
        palette: One RGB colour per channel.
        empty_colour: Colour of valid cells without any class.
        invalid_colour: Colour of invalid cells.

    Returns:
        ``Z x X x 3`` uint8 RGB image, row 0 nearest the camera.
    """
    labels = _as_numpy(labels).astype(bool)
    if labels.ndim != 3:
        raise ValueError(f'colorize_bev expects C x Z x X labels, got shape {labels.shape}')
    if len(palette) < labels.shape[0]:
        raise ValueError(f'colorize_bev: palette has {len(palette)} colours for {labels.shape[0]} classes')
    image = np.empty(labels.shape[1:] + (3, ), dtype=np.uint8)
    image[:] = empty_colour
    for channel, mask in enumerate(labels):
        image[mask] = palette[channel]
    if valid is not None:
        valid = _as_numpy(valid).astype(bool).reshape(labels.shape[1:])
        image[~valid] = invalid_colour
    return image


def bev_to_display(bev: np.ndarray) -> np.ndarray:
    """Grid orientation (row 0 nearest) -> display orientation (nearest row at the bottom)."""
    return np.ascontiguousarray(bev[::-1])


def _figure_to_rgb(figure: Figure) -> np.ndarray:
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _add_palette_legend(figure: Figure, class_names: Sequence[str], palette: Sequence[Colour]) -> None:
    legend = [
        Patch(facecolor=np.asarray(colour) / 255, edgecolor='none', label=name)
        for name, colour in zip(class_names, palette)
    ]
    legend.append(Patch(facecolor=np.asarray(INVALID_COLOUR) / 255, label='invalid'))
    figure.legend(handles=legend, loc='lower center', ncol=8, fontsize=7, frameon=False)


def draw_bev_panel(image: Optional[np.ndarray],
                   pred_labels,
                   pred_probs=None,
                   gt_labels=None,
                   gt_valid=None,
                   pred_valid=None,
                   class_names: Sequence[str] = BEV_CLASSES,
                   palette: Sequence[Colour] = BEV_PALETTE,
                   title: Optional[str] = None,
                   dpi: int = 80,
                   show_valid: bool = False) -> np.ndarray:
    """One picture of a sample: camera image, ground truth, prediction and per-class probability.

    Top row: the camera image, the ground truth (when given) and the prediction, both in the project
    palette with invalid cells black, and with ``show_valid`` the validity mask (white valid, black invalid).
    Below: one probability map per class (0 to 1, ``viridis``) when ``pred_probs`` is given. BEV maps are
    drawn camera at the bottom (:func:`bev_to_display`).

    Args:
        image: ``H x W x 3`` uint8 RGB camera image, or None.
        pred_labels: ``C x Z x X`` predicted classes.
        pred_probs: Optional ``C x Z x X`` per-class probabilities.
        gt_labels: Optional ``C x Z x X`` ground truth.
        gt_valid: Optional ``Z x X`` validity of the ground truth; also masks the prediction unless
            ``pred_valid`` is given (the metric ignores those cells).
        pred_valid: Optional ``Z x X`` mask for the prediction (e.g. the camera's field of view).
        class_names: Channel names for the probability titles and the legend.
        palette: One RGB colour per channel.
        title: Optional figure title.
        dpi: Resolution of the rendered figure.
        show_valid: Add the validity mask of ``gt_valid`` (or ``pred_valid``) as its own map.

    Returns:
        ``H' x W' x 3`` uint8 RGB image of the panel.
    """
    pred_labels = _as_numpy(pred_labels).astype(bool)
    num_classes = pred_labels.shape[0]
    if len(class_names) != num_classes:
        raise ValueError(f'draw_bev_panel: {len(class_names)} class names for {num_classes} channels')
    if pred_valid is None:
        pred_valid = gt_valid
    top = [('camera', image)] if image is not None else []
    if gt_labels is not None:
        top.append(('ground truth', colorize_bev(gt_labels, gt_valid, palette)))
    top.append(('prediction', colorize_bev(pred_labels, pred_valid, palette)))
    mask = gt_valid if gt_valid is not None else pred_valid
    if show_valid and mask is not None:
        mask = _as_numpy(mask).astype(bool).reshape(pred_labels.shape[1:])
        top.append(('valid cells (invalid black)', np.repeat((mask * 255).astype(np.uint8)[..., None], 3, axis=2)))
    prob_cols = 7
    prob_rows = 0 if pred_probs is None else int(np.ceil(num_classes / prob_cols))
    height = 3.4 + 2.1 * prob_rows + 0.6
    figure = Figure(figsize=(2.0 * prob_cols, height), dpi=dpi)
    grid = figure.add_gridspec(
        1 + prob_rows,
        prob_cols,
        height_ratios=[3.0] + [2.0] * prob_rows,
        left=0.02,
        right=0.98,
        bottom=0.6 / height,
        top=1 - (0.75 if title else 0.3) / height,
        wspace=0.08,
        hspace=0.25)
    top_grid = grid[0, :].subgridspec(1, len(top), wspace=0.05)
    for index, (name, picture) in enumerate(top):
        axes = figure.add_subplot(top_grid[0, index])
        axes.imshow(picture if name == 'camera' else bev_to_display(picture), interpolation='nearest')
        axes.set_title(name, fontsize=10)
        axes.set_axis_off()
    if pred_probs is not None:
        probs = _as_numpy(pred_probs).astype(np.float32)
        if probs.shape != pred_labels.shape:
            raise ValueError(f'draw_bev_panel: probabilities {probs.shape} and labels {pred_labels.shape} differ')
        for channel in range(num_classes):
            axes = figure.add_subplot(grid[1 + channel // prob_cols, channel % prob_cols])
            axes.imshow(bev_to_display(probs[channel]), cmap='viridis', vmin=0.0, vmax=1.0, interpolation='nearest')
            axes.set_title(class_names[channel], fontsize=8)
            axes.set_axis_off()
    _add_palette_legend(figure, class_names, palette)
    if title:
        figure.suptitle(title, fontsize=10)
    return _figure_to_rgb(figure)


def draw_comparison_panel(image: Optional[np.ndarray],
                          gt_labels,
                          gt_valid,
                          predictions: Dict[str, object],
                          palette: Sequence[Colour] = BEV_PALETTE,
                          class_names: Sequence[str] = BEV_CLASSES,
                          title: Optional[str] = None,
                          dpi: int = 80) -> np.ndarray:
    """Camera image, ground truth and several models' predictions of one sample side by side.

    Args:
        image: ``H x W x 3`` uint8 RGB camera image, or None.
        gt_labels: ``C x Z x X`` ground truth.
        gt_valid: ``Z x X`` validity; invalid cells are black in every map.
        predictions: model name -> ``C x Z x X`` predicted classes, drawn in this order.
        palette: One RGB colour per channel.
        class_names: Channel names for the legend.
        title: Optional figure title.
        dpi: Resolution of the rendered figure.

    Returns:
        ``H' x W' x 3`` uint8 RGB image.
    """
    pictures = [('camera', image)] if image is not None else []
    pictures.append(('ground truth', bev_to_display(colorize_bev(gt_labels, gt_valid, palette))))
    pictures += [(name, bev_to_display(colorize_bev(labels, gt_valid, palette)))
                 for name, labels in predictions.items()]
    figure = Figure(figsize=(3.0 * len(pictures), 3.6), dpi=dpi)
    grid = figure.add_gridspec(
        1, len(pictures), left=0.01, right=0.99, bottom=0.2, top=0.82 if title else 0.9, wspace=0.05)
    for index, (name, picture) in enumerate(pictures):
        axes = figure.add_subplot(grid[0, index])
        axes.imshow(picture, interpolation='nearest')
        axes.set_title(name, fontsize=10)
        axes.set_axis_off()
    _add_palette_legend(figure, class_names, palette)
    if title:
        figure.suptitle(title, fontsize=10)
    return _figure_to_rgb(figure)
