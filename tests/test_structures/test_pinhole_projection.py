"""structures.pinhole_projection: u = fx x / z + cx, v = fy y / z + cy for arrays and tensors alike, and the
field-of-view mask (ahead of the camera, inside [0, W] x [0, H]) the view transformers, label renderer and
demo share."""
import warnings

import numpy as np
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.structures import bev_plane_points, field_of_view_mask, project_to_image

# fx != fy and cx != cy, so a swapped axis or focal shows.
K = np.array([[1000.0, 0.0, 640.0], [0.0, 800.0, 360.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize('as_tensor', [False, True])
def test_a_point_on_the_optical_axis_lands_on_the_principal_point(as_tensor: bool) -> None:
    points = np.array([[0.0, 0.0, 7.0], [0.0, 0.0, 50.0]])
    if as_tensor:
        pixels = project_to_image(torch.tensor(K), torch.tensor(points)).numpy()
    else:
        pixels = project_to_image(K, points)
    np.testing.assert_allclose(pixels, [[640.0, 360.0], [640.0, 360.0]])


@pytest.mark.parametrize('as_tensor', [False, True])
def test_a_point_at_45_degrees_lands_one_focal_length_off_centre(as_tensor: bool) -> None:
    # x = z: u = cx + fx (right of centre: camera x points right); y = z: v = cy + fy (below: y points down).
    points = np.array([[5.0, 0.0, 5.0], [0.0, 5.0, 5.0], [-2.0, -2.0, 2.0]])
    if as_tensor:
        pixels = project_to_image(torch.tensor(K), torch.tensor(points)).numpy()
    else:
        pixels = project_to_image(K, points)
    np.testing.assert_allclose(pixels, [[1640.0, 360.0], [640.0, 1160.0], [-360.0, -440.0]])


def test_numpy_and_torch_agree_and_broadcast_per_sample_intrinsics() -> None:
    rng = np.random.default_rng(0)
    points = np.stack([rng.uniform(-20, 20, (4, 5)), rng.uniform(-2, 3, (4, 5)), rng.uniform(1, 50, (4, 5))], -1)
    Ks = np.stack([K, K * [[0.5], [0.5], [1.0]]])  # B = 2: the second one of a half-size image
    pixels = project_to_image(Ks[:, None, None], points)  # B x 1 x 1 x 3 x 3 against 4 x 5 x 3
    assert pixels.shape == (2, 4, 5, 2) and pixels.dtype == np.float64
    homogeneous = np.einsum('bij,...j->b...i', Ks, points)
    np.testing.assert_allclose(pixels, homogeneous[..., :2] / homogeneous[..., 2:], rtol=1e-12)
    tensor_pixels = project_to_image(torch.tensor(Ks)[:, None, None], torch.tensor(points))
    assert tensor_pixels.dtype == torch.float64
    np.testing.assert_allclose(tensor_pixels.numpy(), pixels, rtol=1e-12)
    float_pixels = project_to_image(
        torch.tensor(Ks, dtype=torch.float32)[:, None, None], torch.tensor(points, dtype=torch.float32))
    np.testing.assert_allclose(float_pixels.numpy(), pixels, rtol=1e-6, atol=1e-3)


def test_float32_is_kept_under_bfloat16_autocast_and_gradients_flow() -> None:
    points = torch.tensor([[3.3, 1.7, 11.1], [-7.9, 0.4, 23.3]], requires_grad=True)
    intrinsics = torch.tensor(K, dtype=torch.float32)
    reference = project_to_image(intrinsics, points)
    with torch.autocast('cpu', dtype=torch.bfloat16):
        pixels = project_to_image(intrinsics, points)
        mask = field_of_view_mask(intrinsics, points, 1280, 720)
    assert pixels.dtype == torch.float32
    # bfloat16 (8 mantissa bits) would be ~4 px off at u = 940; float32 is exact to ~1e-4 px.
    torch.testing.assert_close(pixels, reference, rtol=0, atol=1e-4)
    assert mask.tolist() == [True, True]
    pixels[:, 0].sum().backward()
    # du / dx = fx / z, du / dz = -fx x / z^2.
    torch.testing.assert_close(points.grad[:, 0], 1000.0 / points.detach()[:, 2])
    torch.testing.assert_close(points.grad[:, 2], -1000.0 * points.detach()[:, 0] / points.detach()[:, 2]**2)


def test_depth_clamp_keeps_points_behind_the_camera_finite() -> None:
    points = torch.tensor([[1.0, 1.0, 0.0], [1.0, 1.0, -3.0]])
    assert not torch.isfinite(project_to_image(torch.tensor(K), points)[0]).all()
    assert torch.isfinite(project_to_image(torch.tensor(K), points, min_depth=1e-5)).all()


@pytest.mark.parametrize('as_tensor', [False, True])
def test_field_of_view_holds_cells_just_inside_the_image_edges_only(as_tensor: bool) -> None:
    # At z = 10 m the image's left and right edges (u = 0, u = 1280) lie at x = -6.4 m and x = 6.4 m.
    eps = 1e-6
    x = np.array([-6.4 - eps, -6.4 + eps, 0.0, 6.4 - eps, 6.4 + eps])
    points = bev_plane_points(x, np.full_like(x, 10.0))
    if as_tensor:
        mask = field_of_view_mask(torch.tensor(K), torch.tensor(points), 1280).numpy()
    else:
        mask = field_of_view_mask(K, points, 1280)
    assert mask.tolist() == [False, True, True, True, False]


def test_field_of_view_edge_is_closed_unless_right_open() -> None:
    # u = 1024 x / z + 640 is exactly 0 and W = 1280 at x / z = -0.625 and 0.625 (exact in binary).
    intrinsics = np.array([[1024.0, 0.0, 640.0], [0.0, 1024.0, 360.0], [0.0, 0.0, 1.0]])
    points = bev_plane_points(np.array([-6.25, 6.25]), np.array([10.0, 10.0]))
    np.testing.assert_array_equal(project_to_image(intrinsics, points)[:, 0], [0.0, 1280.0])
    assert field_of_view_mask(intrinsics, points, 1280).tolist() == [True, True]
    assert field_of_view_mask(intrinsics, points, 1280, right_open=True).tolist() == [True, False]


def test_field_of_view_excludes_points_behind_the_camera() -> None:
    # Mirrored through the pinhole, (1, 0, -10) would land at u = 540, inside the image.
    points = np.array([[1.0, 0.0, 10.0], [1.0, 0.0, -10.0], [0.0, 0.0, 0.0], [1.0, 0.5, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter('error')  # z = 0 is masked, not a division warning
        mask = field_of_view_mask(K, points, 1280, 720)
    assert mask.tolist() == [True, False, False, False]
    tensor_mask = field_of_view_mask(torch.tensor(K), torch.tensor(points), 1280, 720, min_depth=1e-5)
    assert tensor_mask.tolist() == [True, False, False, False]


def test_field_of_view_with_a_height_also_bounds_v() -> None:
    # At z = 8 m the image's top and bottom (v = 0, v = 720) lie at y = -3.6 m and y = 3.6 m.
    points = np.array([[0.0, -3.7, 8.0], [0.0, -3.5, 8.0], [0.0, 3.5, 8.0], [0.0, 3.7, 8.0]])
    assert field_of_view_mask(K, points, 1280, 720).tolist() == [False, True, True, False]
    assert field_of_view_mask(K, points, 1280).all()  # horizontal field of view only


def test_field_of_view_per_camera_width_broadcasts_over_cells() -> None:
    points = bev_plane_points(np.array([[2.0, 6.0]]), np.array([[10.0], [20.0]]))  # 2 x 2 cells
    mask = field_of_view_mask(np.stack([K, K])[:, None, None], points, np.array([1280.0, 1000.0])[:, None, None])
    # u = 100 x + 640 at z = 10 and 50 x + 640 at z = 20: 840, 1240 / 740, 940.
    assert mask.tolist() == [[[True, True], [True, True]], [[True, False], [True, True]]]


def test_bev_plane_points_lie_at_zero_height_in_xz_order() -> None:
    points = bev_plane_points(np.array([-1.0, 2.0]), np.array([[5.0], [7.0]]))
    assert points.shape == (2, 2, 3)
    np.testing.assert_array_equal(points[1, 0], [-1.0, 0.0, 7.0])
    tensor_points = bev_plane_points(torch.tensor([-1.0, 2.0]), torch.tensor([[5.0], [7.0]]))
    assert tensor_points.dtype == torch.float32
    np.testing.assert_array_equal(tensor_points.numpy(), points)
