"""Geometry of PON's dense-transformer pyramid: bands, crops, resampling locations and the flip.

Feature column ``j`` (row ``i``) of a stride-``s`` level is computed at input pixel ``s j + 0.5``
(``s i + 0.5``), and a level has ``ceil(W / s)`` columns (tests/test_structures/test_camera_geometry.py).
"""
import math

import numpy as np
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.models.view_transformers import PONViewTransformer, pon_pyramid_layout
from projects.SemiBEVSeg.semibevseg.structures import (BEVGrid, flip_bev, flip_intrinsics, project_to_image,
                                                       scale_intrinsics)

STRIDES = (8, 16, 32, 64, 128)
# nuScenes-like K of an 800 x 600 input (1600 x 900 scaled by 0.5 / 0.667), principal point off-centre.
K_800 = np.array([[633.2, 0.0, 408.2], [0.0, 844.3, 327.7], [0.0, 0.0, 1.0]])


def feature_levels(batch: int, height: int, width: int, channels: int = 16, seed: int = 0) -> list:
    generator = torch.Generator().manual_seed(seed)
    return [
        torch.randn(batch, channels, math.ceil(height / s), math.ceil(width / s), generator=generator) for s in STRIDES
    ]


def ramp_levels(batch: int, height: int, width: int, mirrored: bool = False, channels: int = 16) -> list:
    """FPN levels of a scene whose features are linear in the pixel, laid out where the network computes them.

    Channel ``c`` of sample ``b`` is ``a + b_u u / W + b_v v / H`` (fixed random coefficients) at column
    ``j``'s pixel ``u = s j + 0.5`` and row ``i``'s ``v = s i + 0.5``. ``mirrored`` gives the levels of the
    horizontally flipped image: its pixel ``u`` shows the original's ``W - u``.
    """
    generator = torch.Generator().manual_seed(0)
    offset, slope_u, slope_v = torch.randn(3, batch, channels, 1, 1, generator=generator, dtype=torch.float64)
    levels = []
    for s in STRIDES:
        u = s * torch.arange(math.ceil(width / s), dtype=torch.float64) + 0.5
        v = s * torch.arange(math.ceil(height / s), dtype=torch.float64)[:, None] + 0.5
        u = width - u if mirrored else u
        levels.append((offset + slope_u * u / width + slope_v * v / height).float())
    return levels


def small_transformer(**kwargs) -> PONViewTransformer:
    torch.manual_seed(0)
    return PONViewTransformer(in_channels=16, out_channels=16, num_groups=4, **kwargs).eval()


def test_layout_is_the_paper_table() -> None:
    layouts = pon_pyramid_layout(BEVGrid().with_resolution(0.5), STRIDES, 630.0, (-2.0, 4.0))
    table = [(layout.stride, layout.z_min, layout.z_max, layout.in_height, layout.out_depth) for layout in layouts]
    assert table == [(8, 39.0, 50.0, 13, 22), (16, 19.5, 39.0, 13, 39), (32, 9.5, 19.5, 13, 20), (64, 4.5, 9.5, 14, 10),
                     (128, 1.0, 4.5, 30, 7)]


@pytest.mark.parametrize('focal', [630.0, 315.0, 700.0])
def test_depth_bands_tile_the_grid_without_gap_or_overlap(focal: float) -> None:
    transformer = PONViewTransformer(reference_focal_length=focal)
    bands = sorted((layout.z_min, layout.z_max) for layout in transformer.layouts)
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
        width = math.ceil(800 / stride)  # 7 columns at stride 128, the last one reaching past the image
        # A polar feature whose channel 0 holds the pixel u each column was computed at and channel 1 each
        # bin's depth: bilinear resampling returns exactly the (u, z) at which every cell was sampled.
        columns = torch.arange(width, dtype=torch.float32)
        polar = torch.stack([(stride * columns + 0.5).expand(depth, width),
                             level.z_centres.float()[:, None].expand(depth, width)])[None]
        sampled = level.resample(polar, K, 800)[0]
        x, z = np.meshgrid(grid.x_centres(), level.z_centres.numpy(), indexing='xy')
        points = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
        u = project_to_image(K_800, points)[:, 0].reshape(x.shape)
        inside = (u > 0.5) & (u < stride * (width - 1) + 0.5)  # between the outermost column centres
        assert inside.sum() >= 10
        np.testing.assert_allclose(sampled[0].numpy()[inside], u[inside], rtol=0, atol=2e-3)
        np.testing.assert_allclose(sampled[1].numpy()[inside], z[inside], rtol=0, atol=1e-4)
        # Cells projecting outside the image are zero, never wrapped; inside it, cells beyond the outermost
        # column centres (up to stride - 1 px at the right edge) read the outermost column.
        outside = (u < 0) | (u > 800)
        assert outside.sum() >= 1 and np.all(sampled[0].numpy()[outside] == 0)
        last = stride * (width - 1) + 0.5
        beyond = (u > last) & (u <= 800)
        assert beyond.sum() >= 1
        np.testing.assert_allclose(sampled[0].numpy()[beyond], last, rtol=0, atol=1e-3)


def test_crop_is_centred_where_y_mid_projects_at_the_band_start() -> None:
    transformer = small_transformer()
    K = torch.tensor(np.stack([K_800, K_800 * np.array([[1, 1, 1], [1, 1.3, 0.6], [1, 1, 1]])]), dtype=torch.float32)
    for level in transformer.levels:
        stride, height = level.layout.stride, level.layout.in_height
        v = 1.0 * K[:, 1, 1].double() / level.layout.z_min + K[:, 1, 2].double()
        v_mid = (v - 0.5) / stride + 0.5  # row i is computed at v = s i + 0.5 and spans [i, i + 1)
        top = level.crop_rows(K).double()
        assert torch.all((top + height / 2 - v_mid).abs() <= 0.5)
        rows_in_level = math.ceil(600 / stride)
        feature = torch.arange(rows_in_level, dtype=torch.float32).view(1, 1, -1, 1).expand(2, 1, -1, 3)
        cropped = level.crop(feature + 1, K)  # value = row index + 1, so zero means padding
        for b in range(2):
            rows = torch.arange(int(top[b]), int(top[b]) + height)
            expected = torch.where((rows >= 0) & (rows < rows_in_level), rows + 1, torch.zeros_like(rows))
            assert torch.equal(cropped[b, 0, :, 0], expected.float())


def test_each_batch_item_uses_its_own_intrinsics() -> None:
    transformer = small_transformer()
    features = feature_levels(2, 600, 800)
    K = torch.tensor(
        np.stack([K_800, K_800 * np.array([[1.2, 1, 0.8], [1, 1.1, 1.2], [1, 1, 1]])]), dtype=torch.float32)
    batched = transformer(features, K, (600, 800))
    for b in range(2):
        alone = transformer([f[b:b + 1] for f in features], K[b:b + 1], (600, 800))
        torch.testing.assert_close(batched[b:b + 1], alone, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize('height, width', [(600, 800), (300, 400)])
def test_a_vertical_line_reaches_the_bev_column_it_projects_to_on_every_level(height: int, width: int,
                                                                              centre_tap_pyramid) -> None:
    transformer = small_transformer()
    x_centres = transformer.feature_grid.x_centres()
    for index, level in enumerate(transformer.levels):
        stride, depth = level.layout.stride, level.layout.out_depth
        column = math.ceil(width / stride) // 2
        image = torch.zeros(1, 1, height, width)
        image[..., stride * column] = 1  # pixel index s j, i.e. continuous u = s j + 0.5
        feature = centre_tap_pyramid(image)[index]
        assert feature.shape[-1] == math.ceil(width / stride)
        assert torch.nonzero(feature[0, 0, 0]).flatten().tolist() == [column]
        # A K that puts the centre of one cell of the band's middle row exactly on the line.
        u, row, focal = stride * column + 0.5, depth // 2, 0.8 * width
        z = level.z_centres[row].item()
        cell = int(np.argmin(np.abs(focal * x_centres / z + width / 2 - u)))
        K = torch.tensor([[[focal, 0.0, u - focal * x_centres[cell] / z], [0.0, focal, height / 2], [0.0, 0.0, 1.0]]])
        bev = level.resample(feature[:, :, :1].expand(-1, -1, depth, -1), K, width)[0, 0]  # out_depth x X
        assert int(bev[row].argmax()) == cell, f'stride {stride}'
        assert bev[row, cell].item() == pytest.approx(1.0, abs=1e-5), f'stride {stride}'


def interior_cells(transformer: PONViewTransformer, K: np.ndarray, width: int) -> np.ndarray:
    """``Z x X`` cells (of the original view) whose pixel lies between the outermost column centres of their
    level in both the image and its mirror (``u`` and ``W - u``) for every ``K`` in the batch, so that
    neither view reads past its outermost columns."""
    x_centres = transformer.feature_grid.x_centres()
    bands = []
    for level in transformer.levels:
        stride = level.layout.stride
        last = stride * (math.ceil(width / stride) - 1) + 0.5
        u = K[:, 0, 0, None, None] * x_centres / level.z_centres.numpy()[:, None] + K[:, 0, 2, None, None]
        bands.append(np.all((u >= 0.5) & (u <= last) & (width - u >= 0.5) & (width - u <= last), axis=0))
    return np.concatenate(bands[::-1])  # nearest (coarsest level) first, as the transformer concatenates


@pytest.mark.parametrize('height, width', [(600, 800), (300, 400)])
def test_mirrored_image_features_and_flipped_intrinsics_give_the_flipped_bev_feature(height: int, width: int) -> None:
    transformer = small_transformer()
    for level in transformer.levels:
        # GroupNorm's statistics run over the level's columns, which are not the mirror of the flipped image's
        # (a property of the network, not of the sampling), and a ReLU kink would add interpolation error:
        # with every level affine in its input, the linear ramps below are resampled exactly.
        level.norm = torch.nn.Identity()
        torch.nn.init.constant_(level.reduce.bias, 20.0)
    K = scale_intrinsics(
        np.stack([K_800, K_800 * np.array([[0.9, 1, 1.06], [1, 1.1, 0.95], [1, 1, 1]])]), width / 800, height / 600)
    K_tensor = torch.tensor(K, dtype=torch.float32)
    out = transformer(ramp_levels(2, height, width), K_tensor, (height, width))
    mirrored = ramp_levels(2, height, width, mirrored=True)
    out_flipped = transformer(mirrored, flip_intrinsics(K_tensor, width), (height, width))
    interior = torch.from_numpy(interior_cells(transformer, K, width))
    for band in torch.split(interior, [level.layout.out_depth for level in transformer.levels][::-1]):
        assert band.sum() >= 10  # every level is checked
    scale = out.abs().max().item()
    # Compared on the original's cells: flip_bev maps the flipped view's cell X - 1 - j onto cell j.
    torch.testing.assert_close(flip_bev(out_flipped)[..., interior], out[..., interior], rtol=0, atol=1e-5 * scale)
    # Content that is the same in every column is consistent on every cell, the image's border cells included.
    constant = [torch.ones_like(level) for level in mirrored]
    torch.testing.assert_close(
        transformer(constant, flip_intrinsics(K_tensor, width), (height, width)),
        flip_bev(transformer(constant, K_tensor, (height, width))),
        rtol=1e-5,
        atol=1e-5)
    # The flipped feature map is not what the network computes on the flipped image (its column j holds the
    # original's column W_l - 1 - j, computed at s (W_l - 1 - j) + 0.5, not at W - s j - 0.5): it must fail.
    out_wrong = transformer([level.flip(-1) for level in ramp_levels(2, height, width)],
                            flip_intrinsics(K_tensor, width), (height, width))
    assert (flip_bev(out_wrong) - out)[..., interior].abs().max() > 1e-3 * scale


def test_wrong_number_of_levels_is_rejected() -> None:
    with pytest.raises(ValueError, match='expects 5 feature levels'):
        small_transformer()(feature_levels(1, 600, 800)[:4], torch.tensor(K_800)[None].float(), (600, 800))
