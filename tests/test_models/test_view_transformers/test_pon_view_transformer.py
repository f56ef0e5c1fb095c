"""Geometry of PON's dense-transformer pyramid: bands, crops, resampling locations and the flip."""
import numpy as np
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.models.view_transformers import PONViewTransformer, pon_pyramid_layout
from projects.SemiBEVSeg.semibevseg.structures import BEVGrid, flip_bev, flip_intrinsics, project_to_image

STRIDES = (8, 16, 32, 64, 128)
# nuScenes-like K of an 800 x 600 input (1600 x 900 scaled by 0.5 / 0.667), principal point off-centre.
K_800 = np.array([[633.2, 0.0, 408.2], [0.0, 844.3, 327.7], [0.0, 0.0, 1.0]])


def feature_levels(batch: int, height: int, width: int, channels: int = 16, seed: int = 0) -> list:
    generator = torch.Generator().manual_seed(seed)
    return [torch.randn(batch, channels, height // s, width // s, generator=generator) for s in STRIDES]


def small_transformer(**kwargs) -> PONViewTransformer:
    torch.manual_seed(0)
    return PONViewTransformer(in_channels=16, out_channels=16, num_groups=4, **kwargs).eval()


def test_layout_is_the_paper_table() -> None:
    layouts = pon_pyramid_layout(BEVGrid().with_resolution(0.5), STRIDES, 630.0, (-2.0, 4.0))
    table = [(l.stride, l.z_min, l.z_max, l.in_height, l.out_depth) for l in layouts]
    assert table == [(8, 39.0, 50.0, 13, 22), (16, 19.5, 39.0, 13, 39), (32, 9.5, 19.5, 13, 20),
                     (64, 4.5, 9.5, 14, 10), (128, 1.0, 4.5, 30, 7)]


@pytest.mark.parametrize('focal', [630.0, 315.0, 700.0])
def test_depth_bands_tile_the_grid_without_gap_or_overlap(focal: float) -> None:
    transformer = PONViewTransformer(reference_focal_length=focal)
    bands = sorted((l.z_min, l.z_max) for l in transformer.layouts)
    assert bands[0][0] == 1.0 and bands[-1][1] == 50.0
    for (_, far), (near, _) in zip(bands[:-1], bands[1:]):
        assert far == near
    # The rows every level writes, concatenated nearest-first, are exactly the feature grid's rows.
    rows = torch.cat([level.z_centres for level in transformer.levels][::-1]).numpy()
    np.testing.assert_allclose(rows, transformer.feature_grid.z_centres(), atol=1e-9)


def test_a_focal_length_whose_finest_band_lies_beyond_the_grid_is_rejected() -> None:
    with pytest.raises(ValueError, match='stride 8 gets depth band'):
        PONViewTransformer(reference_focal_length=1266.0)


def test_output_shape_is_the_feature_grid() -> None:
    features = feature_levels(2, 600, 800)
    out = small_transformer()(features, torch.tensor(K_800, dtype=torch.float32).expand(2, 3, 3), (600, 800))
    assert out.shape == (2, 16, 98, 100)


def test_resampling_location_is_the_projection_of_each_cell_centre() -> None:
    transformer = small_transformer()
    grid = transformer.feature_grid
    K = torch.tensor(K_800, dtype=torch.float32)[None]
    for level in transformer.levels:
        stride, depth = level.layout.stride, level.layout.out_depth
        width = 800 // stride
        # A polar feature whose channel 0 holds each column's centre pixel u and channel 1 each bin's depth:
        # bilinear resampling returns exactly the (u, z) at which every cell was sampled.
        columns = torch.arange(width, dtype=torch.float32)
        polar = torch.stack([(stride * (columns + 0.5)).expand(depth, width),
                             level.z_centres.float()[:, None].expand(depth, width)])[None]
        sampled = level.resample(polar, K)[0]
        x, z = np.meshgrid(grid.x_centres(), level.z_centres.numpy(), indexing='xy')
        points = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
        u = project_to_image(K_800, points)[:, 0].reshape(x.shape)
        inside = (u > stride * 0.5) & (u < stride * (width - 0.5))  # between the outermost column centres
        assert inside.sum() >= 10
        np.testing.assert_allclose(sampled[0].numpy()[inside], u[inside], rtol=0, atol=2e-3)
        np.testing.assert_allclose(sampled[1].numpy()[inside], z[inside], rtol=0, atol=1e-4)
        # Cells projecting beyond the image's last half column fade to zero padding, never wrap or clamp.
        outside = (u < -stride) | (u > stride * (width + 1))
        assert np.all(sampled[0].numpy()[outside] == 0)


def test_crop_is_centred_where_y_mid_projects_at_the_band_start() -> None:
    transformer = small_transformer()
    K = torch.tensor(np.stack([K_800, K_800 * np.array([[1, 1, 1], [1, 1.3, 0.6], [1, 1, 1]])]),
                     dtype=torch.float32)
    for level in transformer.levels:
        stride, height = level.layout.stride, level.layout.in_height
        v_mid = (1.0 * K[:, 1, 1].double() / level.layout.z_min + K[:, 1, 2].double()) / stride
        top = level.crop_rows(K).double()
        assert torch.all((top + height / 2 - v_mid).abs() <= 0.5)
        feature = torch.arange(600 // stride, dtype=torch.float32).view(1, 1, -1, 1).expand(2, 1, -1, 3)
        cropped = level.crop(feature + 1, K)  # value = row index + 1, so zero means padding
        for b in range(2):
            rows = torch.arange(int(top[b]), int(top[b]) + height)
            expected = torch.where((rows >= 0) & (rows < 600 // stride), rows + 1, torch.zeros_like(rows))
            assert torch.equal(cropped[b, 0, :, 0], expected.float())


def test_each_batch_item_uses_its_own_intrinsics() -> None:
    transformer = small_transformer()
    features = feature_levels(2, 600, 800)
    K = torch.tensor(np.stack([K_800, K_800 * np.array([[1.2, 1, 0.8], [1, 1.1, 1.2], [1, 1, 1]])]),
                     dtype=torch.float32)
    batched = transformer(features, K, (600, 800))
    for b in range(2):
        alone = transformer([f[b:b + 1] for f in features], K[b:b + 1], (600, 800))
        torch.testing.assert_close(batched[b:b + 1], alone, rtol=1e-5, atol=1e-5)


def test_flipping_features_and_intrinsics_flips_the_bev_feature() -> None:
    # 1024 x 512: every level covers exactly the image width, so one flipped K serves all levels.
    height, width = 512, 1024
    transformer = small_transformer()
    K = np.stack([[[520.0, 0.0, 463.7], [0.0, 610.0, 231.2], [0.0, 0.0, 1.0]],
                  [[480.0, 0.0, 571.3], [0.0, 500.0, 270.9], [0.0, 0.0, 1.0]]])
    K = torch.tensor(K, dtype=torch.float32)
    features = feature_levels(2, height, width)
    out = transformer(features, K, (height, width))
    out_flipped = transformer([f.flip(-1) for f in features], flip_intrinsics(K, width), (height, width))
    assert out.abs().amax(dim=(0, 1, 3)).min() > 0  # every BEV row carries signal
    torch.testing.assert_close(out_flipped, flip_bev(out), rtol=1e-4, atol=1e-5)
    # The integer-centre flip (cx' = W - 1 - cx) is off by one pixel and must not pass.
    K_wrong = K.clone()
    K_wrong[:, 0, 2] = width - 1 - K[:, 0, 2]
    out_wrong = transformer([f.flip(-1) for f in features], K_wrong, (height, width))
    assert (out_wrong - flip_bev(out)).abs().max() > 1e-3


def test_wrong_number_of_levels_is_rejected() -> None:
    with pytest.raises(ValueError, match='expects 5 feature levels'):
        small_transformer()(feature_levels(1, 600, 800)[:4], torch.tensor(K_800)[None].float(), (600, 800))
