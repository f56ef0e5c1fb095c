import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from projects.SemiBEVSeg.semibevseg.structures import (check_intrinsics, feature_centre_pixel, flip_intrinsics,
                                                       pixel_to_feature, project_to_image, scale_intrinsics,
                                                       yaw_homography, yaw_rotation)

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


@pytest.mark.parametrize('width', [800, 400])
def test_strided_stack_computes_column_j_at_pixel_s_j_plus_half(width: int) -> None:
    # Feed the stack its own pixel coordinate u = k + 0.5: a mirror-symmetric normalised window returns the
    # coordinate of its centre, so every column tells where it was computed. Same-padded windows of ResNet
    # (stem 7x7 s2 p3, max-pool window 3x3 s2 p1, stage 3x3 s2 p1 or 1x1 s2) and FPN's P6 / P7 (3x3 s2 p1).
    x = torch.arange(width, dtype=torch.float64).view(1, 1, 1, -1) + 0.5
    radius, levels = 0, {}  # radius: input pixels each column reads either side of its centre
    for stride, kernel in ((2, 7), (4, 3), (8, 3), (16, 1), (32, 3), (64, 3), (128, 3)):
        weight = torch.full((1, 1, 1, kernel), 1.0 / kernel, dtype=x.dtype)
        x = F.conv2d(x, weight, stride=(1, 2), padding=(0, kernel // 2))
        radius += kernel // 2 * stride // 2
        levels[stride] = (x[0, 0, 0], radius)
    for stride, (level, radius) in levels.items():
        assert level.numel() == math.ceil(width / stride)  # 400 px at stride 128: 4 columns, not 3.125
        columns = torch.arange(level.numel(), dtype=torch.float64)
        # Zero padding pulls border windows in: check the columns that read only image pixels.
        clean = (stride * columns - radius >= 0) & (stride * columns + radius <= width - 1)
        assert clean.sum() >= 2
        torch.testing.assert_close(level[clean], feature_centre_pixel(columns, stride)[clean])
        if stride > 2:
            assert (level[clean] - stride * (columns[clean] + 0.5)).abs().min() > 1
        torch.testing.assert_close(pixel_to_feature(level[clean], stride), columns[clean] + 0.5)


def test_feature_coordinate_of_the_flipped_image() -> None:
    # Column j of the flipped image (width W) is computed at original pixel W - (s j + 0.5): the original's
    # continuous column (W - 1) / s - j + 0.5, generally between two of the original's columns.
    width, stride = 800, 128
    j = np.arange(math.ceil(width / stride))
    original = pixel_to_feature(width - feature_centre_pixel(j, stride), stride)
    np.testing.assert_allclose(original, (width - 1) / stride - j + 0.5)
    np.testing.assert_allclose(pixel_to_feature(feature_centre_pixel(j, stride), stride), j + 0.5)
