import numpy as np
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.structures import BEVGrid, flip_bev


def test_default_grid_is_pon_label_grid() -> None:
    grid = BEVGrid()
    assert grid.shape == (196, 200)
    assert grid.with_resolution(0.5).shape == (98, 100)


def test_cell_centres_sit_in_the_middle_of_cells() -> None:
    grid = BEVGrid()
    x, z = grid.cell_centres()
    assert x[0, 0] == pytest.approx(-25 + 0.125) and z[0, 0] == pytest.approx(1 + 0.125)
    assert x[0, -1] == pytest.approx(25 - 0.125) and z[-1, 0] == pytest.approx(50 - 0.125)
    col, row = grid.metric_to_cell(x, z)
    np.testing.assert_allclose(col - 0.5, np.arange(200)[None].repeat(196, 0))
    np.testing.assert_allclose(row - 0.5, np.arange(196)[:, None].repeat(200, 1))


def test_horizontal_flip_is_an_exact_mirror() -> None:
    grid = BEVGrid()
    x, z = grid.cell_centres()
    np.testing.assert_allclose(x[:, ::-1], -x)
    np.testing.assert_allclose(z[:, ::-1], z)
    marker = torch.zeros(1, 196, 200)
    marker[0, 3, 10] = 1
    assert flip_bev(marker)[0, 3, 189] == 1


def test_bev_to_camera_affine_maps_cell_centres() -> None:
    grid = BEVGrid()
    affine = grid.bev_to_camera_affine()
    x, z = grid.cell_centres()
    point = affine @ np.array([7 + 0.5, 11 + 0.5, 1.0])
    assert point[0] == pytest.approx(x[11, 7]) and point[1] == pytest.approx(z[11, 7])


@pytest.mark.parametrize('kwargs', [dict(resolution=0.0), dict(x_min=0.0, x_max=-1.0), dict(resolution=0.3)])
def test_invalid_grids_are_refused(kwargs) -> None:
    with pytest.raises(ValueError):
        BEVGrid(**kwargs)
