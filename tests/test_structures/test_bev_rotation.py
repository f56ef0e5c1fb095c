"""BEV rotation about the camera origin: one cell mapping, numpy labels and torch maps alike."""
import math

import cv2
import numpy as np
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.structures import (BEVGrid, bev_rotation_matrix, bev_rotation_sources,
                                                       homography_to_cv2, rotate_bev_label, warp_bev_maps, yaw_rotation)

GRID = BEVGrid()  # x in [-25, 25], z in [1, 50], 0.25 m: 196 x 200
# A camera yawed right by +90 deg sees the point 20.125 m to its right (x = 20.125, z = 5.125: row 16,
# column 180) straight ahead at 20.125 m, and the point 5.125 m ahead on its left: x' = -5.125, z' = 20.125,
# row 76, column 79.
SOURCE_CELL, TARGET_CELL = (16, 180), (76, 79)


def one_cell_label() -> np.ndarray:
    labels = np.zeros((1, *GRID.shape), dtype=bool)
    labels[(0, *SOURCE_CELL)] = True
    return labels


def test_the_matrix_is_the_x_z_block_of_the_camera_yaw() -> None:
    for degrees in (-90.0, -35.0, 0.0, 12.5, 90.0):
        alpha = math.radians(degrees)
        expected = yaw_rotation(alpha)[np.ix_([0, 2], [0, 2])]
        np.testing.assert_array_equal(bev_rotation_matrix(alpha), expected)
        np.testing.assert_allclose(
            bev_rotation_matrix(torch.tensor([alpha, alpha], dtype=torch.float64)).numpy(),
            np.stack([expected, expected]),
            rtol=0,
            atol=1e-15)
    x, z = GRID.cell_centres()
    assert GRID.x_centres()[SOURCE_CELL[1]] == 20.125 and GRID.z_centres()[SOURCE_CELL[0]] == 5.125
    assert GRID.x_centres()[TARGET_CELL[1]] == -5.125 and GRID.z_centres()[TARGET_CELL[0]] == 20.125
    # The output cell (76, 79) takes its value from A^T of its centre, the cell (16, 180).
    x_src, z_src = bev_rotation_sources(x, z, bev_rotation_matrix(math.radians(90)))
    np.testing.assert_allclose([x_src[TARGET_CELL], z_src[TARGET_CELL]], [20.125, 5.125], atol=1e-12)


def test_a_label_rotated_by_plus_90_degrees_moves_to_the_known_cell() -> None:
    valid = np.ones(GRID.shape, dtype=bool)
    rotated, rotated_valid = rotate_bev_label(one_cell_label(), valid, math.radians(90), GRID)
    assert list(zip(*np.nonzero(rotated[0]))) == [TARGET_CELL]
    # The opposite yaw sends that cell off the grid (z' = -20.125): it is nowhere and the view has shrunk.
    wrong_sign, _ = rotate_bev_label(one_cell_label(), valid, math.radians(-90), GRID)
    assert not wrong_sign.any()
    assert rotated_valid[TARGET_CELL] and not rotated_valid.all()


@pytest.mark.parametrize('mode', ['nearest', 'bilinear'])
def test_a_map_warped_by_plus_90_degrees_moves_to_the_known_cell(mode: str) -> None:
    bev = torch.from_numpy(one_cell_label()).float()[None]  # 1 x 1 x Z x X
    warped, inside = warp_bev_maps(bev, torch.from_numpy(bev_rotation_matrix(math.radians(90)))[None], GRID, mode)
    assert warped.shape == bev.shape and inside.shape == (1, 1, *GRID.shape)
    assert torch.nonzero(warped[0, 0] > 0.5).tolist() == [list(TARGET_CELL)]
    assert warped[(0, 0, *TARGET_CELL)] == pytest.approx(1.0, abs=1e-5)  # cell centre onto cell centre
    # Coarser maps of the same extents (the 98 x 100 features) rotate about the same camera origin.
    coarse = torch.nn.functional.avg_pool2d(bev, 2)
    coarse_warped, _ = warp_bev_maps(coarse, torch.from_numpy(bev_rotation_matrix(math.radians(90)))[None], GRID, mode)
    assert torch.nonzero(coarse_warped[0, 0] > 0.1).tolist() == [[TARGET_CELL[0] // 2, TARGET_CELL[1] // 2]]


@pytest.mark.parametrize('degrees', [-33.0, -7.5, 21.0, 35.0])
def test_numpy_labels_and_torch_maps_rotate_alike(degrees: float) -> None:
    rng = np.random.default_rng(int(degrees) + 100)
    # Blocks of 4 x 4 cells, so a cell whose pre-image lands on a boundary is rare.
    labels = np.kron(rng.random((3, 49, 50)) < 0.4, np.ones((4, 4))).astype(bool)
    valid = np.kron(rng.random((49, 50)) < 0.8, np.ones((4, 4))).astype(bool)
    alpha = math.radians(degrees)
    expected_labels, expected_valid = rotate_bev_label(labels, valid, alpha, GRID)
    maps = torch.from_numpy(np.concatenate([labels, valid[None]])).float()[None]
    warped, inside = warp_bev_maps(
        maps, bev_rotation_matrix(torch.tensor([alpha], dtype=torch.float64)), GRID, mode='nearest')
    warped = (warped[0] > 0.5) & inside[0]
    np.testing.assert_array_equal(warped[:-1].numpy(), expected_labels)
    np.testing.assert_array_equal(warped[-1].numpy(), expected_valid)


def test_a_map_that_does_not_tile_the_grid_is_named() -> None:
    with pytest.raises(ValueError, match='50 x 100 map does not tile'):
        warp_bev_maps(torch.zeros(1, 1, 50, 100), torch.eye(2)[None], GRID)


def test_cv2_homography_shifts_pixel_centres_by_half_a_pixel() -> None:
    doubling = np.diag([2.0, 2.0, 1.0])
    # u' = 2 u in continuous pixels is u'_cv2 + 0.5 = 2 (u_cv2 + 0.5), i.e. u'_cv2 = 2 u_cv2 + 0.5.
    np.testing.assert_allclose(homography_to_cv2(doubling), [[2.0, 0.0, 0.5], [0.0, 2.0, 0.5], [0.0, 0.0, 1.0]])
    # cv2.resize aligns pixel centres (the continuous convention), so the warp by the doubling reproduces it.
    img = np.random.default_rng(0).random((12, 16)).astype(np.float32)
    warped = cv2.warpPerspective(
        img, homography_to_cv2(doubling), (32, 24), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    resized = cv2.resize(img, (32, 24), interpolation=cv2.INTER_LINEAR)
    np.testing.assert_allclose(warped[1:-1, 1:-1], resized[1:-1, 1:-1], atol=0.02)
