import math

import numpy as np
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.structures import (check_intrinsics, flip_intrinsics, project_to_image,
                                                       scale_intrinsics, yaw_homography, yaw_rotation)

K = np.array([[1266.4, 0.0, 816.3], [0.0, 1266.4, 491.5], [0.0, 0.0, 1.0]])


def test_flip_mirrors_projection_of_mirrored_point() -> None:
    width = 1600
    point = np.array([[3.2, 1.1, 17.0]])
    mirrored = point * np.array([-1.0, 1.0, 1.0])
    u, v = project_to_image(K, point)[0]
    u_flip, v_flip = project_to_image(flip_intrinsics(K, width), mirrored)[0]
    assert u_flip == pytest.approx(width - u)
    assert v_flip == pytest.approx(v)


def test_flip_returns_a_copy_for_arrays_and_tensors() -> None:
    K_tensor = torch.tensor(K).unsqueeze(0)
    flipped = flip_intrinsics(K_tensor, 1600)
    assert K_tensor[0, 0, 2] == pytest.approx(816.3)
    assert flipped[0, 0, 2] == pytest.approx(1600 - 816.3)
    flip_intrinsics(K, 1600)
    assert K[0, 2] == pytest.approx(816.3)


def test_scale_intrinsics_matches_resized_pixel_centres() -> None:
    # A point projecting to pixel-centre coordinate u lands at u * s after a resize by s.
    point = np.array([[-4.0, 0.7, 21.0]])
    u, v = project_to_image(K, point)[0]
    u2, v2 = project_to_image(scale_intrinsics(K, 0.5, 600 / 900), point)[0]
    assert u2 == pytest.approx(u * 0.5) and v2 == pytest.approx(v * 600 / 900)


def test_yaw_rotation_turns_camera_towards_positive_x() -> None:
    alpha = math.radians(30)
    ahead = yaw_rotation(alpha) @ np.array([0.0, 0.0, 10.0])
    assert ahead[0] == pytest.approx(-10 * math.sin(alpha)) and ahead[2] == pytest.approx(10 * math.cos(alpha))
    right = yaw_rotation(alpha) @ np.array([10 * math.sin(alpha), 0.0, 10 * math.cos(alpha)])
    np.testing.assert_allclose(right, [0.0, 0.0, 10.0], atol=1e-12)


def test_yaw_homography_maps_pixels_of_rotated_points() -> None:
    alpha = math.radians(-20)
    points = np.array([[1.0, 1.5, 12.0], [-6.0, 1.5, 30.0], [2.0, -0.5, 8.0]])
    original = project_to_image(K, points)
    rotated = project_to_image(K, points @ yaw_rotation(alpha).T)
    homogeneous = np.c_[original, np.ones(3)] @ yaw_homography(K, alpha).T
    np.testing.assert_allclose(homogeneous[:, :2] / homogeneous[:, 2:], rotated, atol=1e-9)


@pytest.mark.parametrize('bad', [np.diag([0.0, 1.0, 1.0]), np.diag([1.0, -5.0, 1.0]), np.eye(2)])
def test_check_intrinsics_refuses_bad_matrices(bad) -> None:
    with pytest.raises(ValueError, match='cam2img'):
        check_intrinsics(bad)
