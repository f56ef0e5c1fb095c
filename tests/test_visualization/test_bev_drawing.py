"""BEV drawing: project palette, invalid cells black, objects over ground, camera at the bottom of the picture."""
import numpy as np
import pytest

from projects.SemiBEVSeg.semibevseg.datasets.bev_palette import BEV_PALETTE
from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES
from projects.SemiBEVSeg.semibevseg.visualization import (EMPTY_COLOUR, INVALID_COLOUR, bev_to_display, colorize_bev,
                                                          draw_bev_panel, draw_comparison_panel)

CAR = BEV_CLASSES.index('car')
DRIVABLE = BEV_CLASSES.index('drivable_area')


def labels_with_car_on_road(shape=(196, 200)) -> np.ndarray:
    labels = np.zeros((len(BEV_CLASSES), ) + shape, dtype=bool)
    labels[DRIVABLE, 10:60, 50:150] = True
    labels[CAR, 20:30, 90:100] = True
    return labels


def test_colorize_bev_uses_the_dataset_palette_objects_over_ground_and_black_invalid_cells() -> None:
    labels = labels_with_car_on_road()
    valid = np.ones(labels.shape[1:], dtype=bool)
    valid[:, :40] = False
    valid[25, 95] = False  # inside the car: invalid wins over any class
    image = colorize_bev(labels, valid)
    assert image.shape == (196, 200, 3) and image.dtype == np.uint8
    assert tuple(image[15, 60]) == BEV_PALETTE[DRIVABLE]
    assert tuple(image[22, 92]) == BEV_PALETTE[CAR]  # the car is painted over the drivable area it stands on
    assert tuple(image[25, 95]) == INVALID_COLOUR == (0, 0, 0)
    assert tuple(image[100, 20]) == INVALID_COLOUR
    assert tuple(image[150, 180]) == EMPTY_COLOUR
    # A 1 x Z x X validity (as PackBEVSegInputs stores it) works the same.
    np.testing.assert_array_equal(colorize_bev(labels, valid[None]), image)


def test_colorize_bev_refuses_wrong_shapes() -> None:
    with pytest.raises(ValueError, match='C x Z x X'):
        colorize_bev(np.zeros((196, 200), dtype=bool))
    with pytest.raises(ValueError, match='palette has 2 colours for 14 classes'):
        colorize_bev(np.zeros((14, 4, 4), dtype=bool), palette=BEV_PALETTE[:2])


def test_display_puts_the_nearest_row_at_the_bottom() -> None:
    bev = np.zeros((196, 200, 3), dtype=np.uint8)
    bev[0, :] = 255  # row 0 is z = z_min, nearest the camera
    shown = bev_to_display(bev)
    assert shown[-1].min() == 255 and shown[:-1].max() == 0


def test_panels_are_rgb_images_holding_the_palette_colours() -> None:
    labels = labels_with_car_on_road()
    valid = np.ones(labels.shape[1:], dtype=bool)
    valid[:, :40] = False
    probs = labels.astype(np.float32) * 0.9
    camera = np.full((300, 400, 3), 90, dtype=np.uint8)
    panel = draw_bev_panel(camera, labels, pred_probs=probs, gt_labels=labels, gt_valid=valid, title='sample')
    assert panel.ndim == 3 and panel.shape[2] == 3 and panel.dtype == np.uint8
    colours = {tuple(c) for c in panel.reshape(-1, 3)}
    assert BEV_PALETTE[DRIVABLE] in colours and BEV_PALETTE[CAR] in colours and INVALID_COLOUR in colours
    comparison = draw_comparison_panel(camera, labels, valid, {'a': labels, 'b': np.zeros_like(labels)})
    assert comparison.shape[2] == 3 and BEV_PALETTE[CAR] in {tuple(c) for c in comparison.reshape(-1, 3)}
    with pytest.raises(ValueError, match='3 class names for 14 channels'):
        draw_bev_panel(None, labels, class_names=('a', 'b', 'c'))
