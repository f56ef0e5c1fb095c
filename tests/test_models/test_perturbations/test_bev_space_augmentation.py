"""BEV-space rotate / flip: one transform for feature and target, in the grid's convention."""
import math

import numpy as np
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.datasets.transforms.conjoint_rotation import rotate_bev_label
from projects.SemiBEVSeg.semibevseg.models.perturbations import BEVSpaceAugmentation
from projects.SemiBEVSeg.semibevseg.structures import BEVGrid, flip_bev, yaw_rotation


def rotation_matrix(alpha: float) -> torch.Tensor:
    return torch.as_tensor(yaw_rotation(alpha)[np.ix_([0, 2], [0, 2])], dtype=torch.float32)[None]


@pytest.mark.parametrize('alpha_degrees', [-30.0, 12.0])
def test_label_rotation_agrees_with_conjoint_rotation_of_the_label(alpha_degrees: float) -> None:
    # Same rotation about the camera origin as ConjointRotation applies to labels (numpy, float64).
    alpha = math.radians(alpha_degrees)
    generator = torch.Generator().manual_seed(0)
    labels = torch.rand(1, 14, 196, 200, generator=generator) > 0.5
    valid = torch.rand(1, 1, 196, 200, generator=generator) > 0.2
    warped_labels, warped_valid = BEVSpaceAugmentation().warp_labels(labels, valid, rotation_matrix(alpha))
    expected_labels, expected_valid = rotate_bev_label(labels[0].numpy(), valid[0, 0].numpy(), alpha, BEVGrid())
    # float32 sampling may pick the neighbour for centres within ~1e-5 cells of a cell edge.
    assert (warped_valid[0, 0].numpy() == expected_valid).mean() > 0.999
    assert (warped_labels[0].numpy() == expected_labels).mean() > 0.999


def test_flip_is_the_mirror_and_identity_is_the_identity() -> None:
    augmentation = BEVSpaceAugmentation()
    feature = torch.randn(1, 8, 98, 100)
    mirror = torch.tensor([[[-1.0, 0.0], [0.0, 1.0]]])
    flipped, inside = augmentation.warp(feature, mirror)
    # grid_sample works in float32: sampling at a cell centre is exact to ~1e-5 cells. Half a cell off
    # (PON's corner convention) would mix neighbours and miss by O(1).
    torch.testing.assert_close(flipped, flip_bev(feature), atol=2e-4, rtol=0)
    assert inside.all()
    same, _ = augmentation.warp(feature, torch.eye(2)[None])
    torch.testing.assert_close(same, feature, atol=2e-4, rtol=0)


def test_feature_and_label_grids_rotate_together() -> None:
    alpha = math.radians(25)
    augmentation = BEVSpaceAugmentation()
    centre = np.array([4.0, 20.0])
    fine, coarse = BEVGrid(), BEVGrid().with_resolution(0.5)
    maps = []
    for grid in (fine, coarse):
        x, z = grid.cell_centres()
        maps.append(torch.as_tensor(np.hypot(x - centre[0], z - centre[1]) < 3.0, dtype=torch.float32)[None, None])
    label_warped, _ = augmentation.warp(maps[0], rotation_matrix(alpha), mode='nearest')
    feature_warped, _ = augmentation.warp(maps[1], rotation_matrix(alpha))
    expected = yaw_rotation(alpha)[np.ix_([0, 2], [0, 2])] @ centre
    for warped, grid in ((label_warped, fine), (feature_warped, coarse)):
        x, z = grid.cell_centres()
        weights = warped[0, 0].numpy()
        centroid = np.array([(weights * x).sum(), (weights * z).sum()]) / weights.sum()
        np.testing.assert_allclose(centroid, expected, atol=0.05)


def test_cells_from_outside_the_grid_are_invalid() -> None:
    labels = torch.ones(1, 14, 196, 200, dtype=torch.bool)
    valid = torch.ones(1, 1, 196, 200, dtype=torch.bool)
    warped_labels, warped_valid = BEVSpaceAugmentation().warp_labels(labels, valid, rotation_matrix(math.radians(30)))
    assert not warped_valid[0, 0, -1, 0] and warped_valid[0, 0, 100, 100]
    assert not (warped_labels & ~warped_valid).any()


def test_sampled_matrices_follow_the_switches() -> None:
    torch.manual_seed(0)
    assert torch.equal(BEVSpaceAugmentation().sample(4, torch.device('cpu')), torch.eye(2).expand(4, 2, 2))
    flips = BEVSpaceAugmentation(flip_prob=1.0).sample(4, torch.device('cpu'))
    assert torch.allclose(torch.linalg.det(flips), -torch.ones(4))
    rotations = BEVSpaceAugmentation(rotate_range=20.0, rotate_prob=1.0).sample(256, torch.device('cpu'))
    angles = torch.atan2(rotations[:, 1, 0], rotations[:, 0, 0])
    assert angles.abs().max() <= math.radians(20) + 1e-6 and (angles > 0).any() and (angles < 0).any()
    with pytest.raises(ValueError, match='flip_prob'):
        BEVSpaceAugmentation(flip_prob=2.0)
    with pytest.raises(ValueError, match='does not tile'):
        BEVSpaceAugmentation().warp(torch.zeros(1, 1, 50, 100), torch.eye(2)[None])
