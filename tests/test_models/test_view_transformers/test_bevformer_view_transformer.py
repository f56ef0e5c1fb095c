"""BEVFormer VT: pillar reference points, where deformable attention reads them, and the flip.

Feature column ``j`` (row ``i``) of a stride-``s`` level is computed at input pixel ``s j + 0.5``
(``s i + 0.5``), and a level has ``ceil(W / s)`` columns (tests/test_structures/test_camera_geometry.py).
"""
import math
from typing import Tuple

import numpy as np
import pytest
import torch
from mmcv.ops.multi_scale_deform_attn import multi_scale_deformable_attn_pytorch
from mmdet3d.registry import MODELS

from projects.SemiBEVSeg.semibevseg.models.view_transformers import BEVFormerViewTransformer
from projects.SemiBEVSeg.semibevseg.models.view_transformers.bevformer_layers import (PillarCrossAttention,
                                                                                      level_reference_points,
                                                                                      pillar_points,
                                                                                      project_pillar_points)
from projects.SemiBEVSeg.semibevseg.structures import (BEVGrid, flip_bev, flip_intrinsics, project_to_image,
                                                       scale_intrinsics)

IMG_SHAPE = (600, 800)  # H, W of the network input
# nuScenes CAM_FRONT intrinsics resized from 1600 x 900 to 800 x 600.
NUSCENES_K = scale_intrinsics(
    np.array([[1266.4, 0.0, 816.3], [0.0, 1266.4, 491.5], [0.0, 0.0, 1.0]]), 800 / 1600, 600 / 900)
HEIGHTS = (-2.0, 0.0, 1.5, 4.0)  # y down; 1.5 m is the ground under a camera mounted 1.5 m high
STRIDES = (8, 16, 32, 64, 128)


def sample_at(value: torch.Tensor, reference_points: torch.Tensor) -> torch.Tensor:
    """What mmcv's deformable attention reads at ``reference_points`` (zero offsets, one point).

    value: B x C x H x W; reference_points: B x Q x 2 -> B x Q x C.
    """
    batch_size, channels, height, width = value.shape
    flat = value.flatten(2).transpose(1, 2).reshape(batch_size, height * width, 1, channels)
    locations = reference_points[:, :, None, None, None, :]  # B x Q x heads x levels x points x 2
    weights = torch.ones(locations.shape[:-1])
    return multi_scale_deformable_attn_pytorch(flat, torch.tensor([[height, width]]), locations, weights)


def test_ground_pillar_point_projects_to_the_pixel_of_the_cell_centre() -> None:
    # Hand-picked cell of the 0.5 m grid: column 50, row 8 has its centre at x = 0.25 m, z = 5.25 m;
    # a corner or off-by-one convention would give x = 0 or z = 4.75 / 5.75.
    grid = BEVGrid().with_resolution(0.5)
    K = torch.tensor([[[100.0, 0.0, 400.0], [0.0, 100.0, 300.0], [0.0, 0.0, 1.0]]])
    pixels, visible = project_pillar_points(pillar_points(grid, HEIGHTS), K, IMG_SHAPE)
    query = 8 * grid.num_cols + 50
    expected_u = 400.0 + 100.0 * 0.25 / 5.25
    for k, y in enumerate(HEIGHTS):
        expected_v = 300.0 + 100.0 * y / 5.25
        assert pixels[0, query, k, 0] == pytest.approx(expected_u, abs=1e-3)
        assert pixels[0, query, k, 1] == pytest.approx(expected_v, abs=1e-3)
        assert visible[0, query, k]


def test_every_pillar_point_back_projects_onto_its_cell_at_its_height() -> None:
    grid = BEVGrid().with_resolution(0.5)
    K = torch.as_tensor(NUSCENES_K, dtype=torch.float32)[None]
    pixels, visible = project_pillar_points(pillar_points(grid, HEIGHTS), K, IMG_SHAPE)
    pixels = pixels[0].double().numpy()  # N x D x 2
    rays = np.concatenate([pixels, np.ones_like(pixels[..., :1])], -1) @ np.linalg.inv(NUSCENES_K).T
    x, z = grid.cell_centres()
    # Intersect each pixel's ray with the cell's depth plane: it must pass through (x, y_k).
    hits = rays * (z.reshape(-1, 1, 1) / rays[..., 2:])
    np.testing.assert_allclose(hits[..., 0], np.broadcast_to(x.reshape(-1, 1), hits.shape[:2]), atol=1e-3)
    np.testing.assert_allclose(hits[..., 1], np.broadcast_to(np.array(HEIGHTS), hits.shape[:2]), atol=1e-3)
    # Visibility agrees with the shared numpy projection: inside [0, W] x [0, H].
    points = pillar_points(grid, HEIGHTS).reshape(-1, 3).double().numpy()
    uv = project_to_image(NUSCENES_K, points)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] <= 800) & (uv[:, 1] >= 0) & (uv[:, 1] <= 600)
    np.testing.assert_array_equal(visible[0].reshape(-1).numpy(), inside)
    ground = HEIGHTS.index(1.5)
    assert 0.3 < visible[0, :, ground].float().mean() < 0.9  # the frustum, not all or nothing


@pytest.mark.parametrize('height, width', [(600, 800), (300, 400)])
def test_deformable_attention_reads_the_projected_pixel_on_every_level(height: int, width: int) -> None:
    # Levels holding the pixel (u, v) = (s j + 0.5, s i + 0.5) each cell was computed at, ceil(W / s) wide:
    # bilinear sampling at a reference point must return that point's pixel on every level.
    grid = BEVGrid().with_resolution(0.5)
    K = torch.as_tensor(scale_intrinsics(NUSCENES_K, width / 800, height / 600), dtype=torch.float32)[None]
    pixels, visible = project_pillar_points(pillar_points(grid, HEIGHTS), K, (height, width))
    shapes = torch.tensor([[math.ceil(height / s), math.ceil(width / s)] for s in STRIDES])
    reference = level_reference_points(pixels, shapes, STRIDES).reshape(1, -1, len(STRIDES), 2).double()
    pixels = pixels.reshape(1, -1, 2).double()
    for level, (stride, (rows, cols)) in enumerate(zip(STRIDES, shapes.tolist())):
        v, u = torch.meshgrid(stride * torch.arange(rows) + 0.5, stride * torch.arange(cols) + 0.5, indexing='ij')
        sampled = sample_at(torch.stack([u, v])[None].double(), reference[:, :, level])
        interior = visible.reshape(1, -1) & (pixels >= 0.5).all(-1) & \
            (pixels <= pixels.new_tensor([u.max(), v.max()])).all(-1)  # between the outermost centres
        assert interior.sum() > 100
        # float32 reference points: ~1e-7 of the width.
        torch.testing.assert_close(sampled[interior], pixels[interior], atol=2e-4, rtol=0)


def test_flipping_image_and_K_moves_each_pillar_point_to_the_mirrored_pixel_of_the_mirrored_cell() -> None:
    grid = BEVGrid().with_resolution(0.5)
    K = torch.as_tensor(NUSCENES_K, dtype=torch.float32)[None]
    points = pillar_points(grid, HEIGHTS)
    pixels, visible = project_pillar_points(points, K, IMG_SHAPE)
    flipped_pixels, flipped_visible = project_pillar_points(points, flip_intrinsics(K, 800), IMG_SHAPE)
    shape = (grid.num_rows, grid.num_cols, len(HEIGHTS))
    pixels, visible = pixels.reshape(*shape, 2), visible.reshape(shape)
    # Cell column j -> X - 1 - j; pixel u -> W - u, v unchanged.
    mirrored = flipped_pixels.reshape(*shape, 2).flip(1)
    torch.testing.assert_close(mirrored[..., 0], 800 - pixels[..., 0], atol=2e-3, rtol=0)
    torch.testing.assert_close(mirrored[..., 1], pixels[..., 1], atol=2e-3, rtol=0)
    assert torch.equal(flipped_visible.reshape(shape).flip(1), visible)


def as_sampler(attention: PillarCrossAttention) -> PillarCrossAttention:
    """Zero sampling offsets and uniform attention: every query reads exactly at its reference points."""
    deformable = attention.deformable_attention
    for linear in (deformable.sampling_offsets, deformable.attention_weights):
        torch.nn.init.zeros_(linear.weight)
        torch.nn.init.zeros_(linear.bias)
    return attention.eval()


def sampler_view_transformer(channels: int, heights: Tuple[float, ...] = (0.0, 1.0)) -> BEVFormerViewTransformer:
    """A BEVFormer VT on the 98 x 100 grid whose first cross-attention is a pure sampler."""
    torch.manual_seed(0)
    view_transformer = small_view_transformer(
        in_channels=channels,
        num_levels=len(STRIDES),
        embed_dims=channels,
        query_resolution=None,
        num_layers=1,
        pillar_heights=heights)
    as_sampler(view_transformer.layers[0].cross_attention)
    return view_transformer.eval()


def sampled_bev(view_transformer: BEVFormerViewTransformer, value: torch.Tensor, shapes: torch.Tensor,
                cam2img: torch.Tensor, img_shape: Tuple[int, int]) -> torch.Tensor:
    """``B x C x Z x X``: what the VT's first cross-attention reads for each cell from ``B x S x C`` values."""
    reference, visible = view_transformer.reference_points(cam2img, img_shape, shapes)
    start = torch.cat([shapes.new_zeros(1), shapes.prod(1).cumsum(0)[:-1]])
    batch_size, _, channels = value.shape
    query = value.new_zeros(batch_size, reference.shape[1], channels)
    read = view_transformer.layers[0].cross_attention(query, query, value, reference, visible, shapes, start)
    return read.transpose(1, 2).reshape(batch_size, channels, *view_transformer.query_grid.shape)


@pytest.mark.parametrize('height, width', [(600, 800), (300, 400)])
def test_a_vertical_line_reaches_the_bev_column_it_projects_to_on_every_level(height: int, width: int,
                                                                              centre_tap_pyramid) -> None:
    view_transformer = sampler_view_transformer(channels=4, heights=(0.0, ))
    deformable = view_transformer.layers[0].cross_attention.deformable_attention
    for linear in (deformable.value_proj, deformable.output_proj):  # read the value as it is
        torch.nn.init.eye_(linear.weight)
        torch.nn.init.zeros_(linear.bias)
    grid = view_transformer.query_grid
    x_centres, row = grid.x_centres(), 18
    z = grid.z_centres()[row]  # 10.25 m
    for index, stride in enumerate(STRIDES):
        column = math.ceil(width / stride) // 2
        image = torch.zeros(1, 1, height, width)
        image[..., stride * column] = 1  # pixel index s j, i.e. continuous u = s j + 0.5
        levels = centre_tap_pyramid(image)
        assert torch.nonzero(levels[index][0, 0, 0]).flatten().tolist() == [column]
        levels = [level if other == index else torch.zeros_like(level) for other, level in enumerate(levels)]
        shapes = torch.tensor([level.shape[-2:] for level in levels])
        value = torch.cat([level.flatten(2).transpose(1, 2) for level in levels], dim=1).expand(-1, -1, 4)
        # A K that puts the centre of cell (row, cell) exactly on the line.
        u, focal = stride * column + 0.5, 0.8 * width
        cell = int(np.argmin(np.abs(focal * x_centres / z + width / 2 - u)))
        K = torch.tensor([[[focal, 0.0, u - focal * x_centres[cell] / z], [0.0, focal, height / 2], [0.0, 0.0, 1.0]]])
        # Uniform weights over the levels: the line's level contributes 1 / L of what it holds.
        bev = sampled_bev(view_transformer, value, shapes, K, (height, width))[0, 0] * len(STRIDES)
        assert int(bev[row].argmax()) == cell, f'stride {stride}'
        assert bev[row, cell].item() == pytest.approx(1.0, abs=1e-5), f'stride {stride}'


def ramp_value(batch: int,
               height: int,
               width: int,
               mirrored: bool = False,
               channels: int = 8) -> Tuple[torch.Tensor, torch.Tensor]:
    """Flattened levels ``B x S x C`` (and ``L x 2`` shapes) of a scene linear in the pixel, laid out where the
    network computes each cell (``u = s j + 0.5``); ``mirrored``: those of the flipped image (``u -> W - u``)."""
    generator = torch.Generator().manual_seed(0)
    offset, slope_u, slope_v = torch.randn(3, batch, channels, 1, 1, generator=generator, dtype=torch.float64)
    levels = []
    for s in STRIDES:
        u = s * torch.arange(math.ceil(width / s), dtype=torch.float64) + 0.5
        v = s * torch.arange(math.ceil(height / s), dtype=torch.float64)[:, None] + 0.5
        u = width - u if mirrored else u
        levels.append((offset + slope_u * u / width + slope_v * v / height).float())
    shapes = torch.tensor([level.shape[-2:] for level in levels])
    return torch.cat([level.flatten(2).transpose(1, 2) for level in levels], dim=1), shapes


@pytest.mark.parametrize('height, width', [(600, 800), (300, 400)])
def test_mirrored_image_features_and_flipped_K_give_the_flipped_bev_reading(height: int, width: int) -> None:
    # The learned queries and offsets of a BEVFormer are not mirror-symmetric (nor need they be): the
    # geometry under test is where each cell reads the image, through the VT's reference points and its
    # cross-attention with zero offsets. Value and output projections stay random (linear).
    heights = (0.0, 1.0)
    view_transformer = sampler_view_transformer(channels=8, heights=heights)
    K = scale_intrinsics(
        np.stack([NUSCENES_K, NUSCENES_K * np.array([[0.9, 1, 1.06], [1, 1.1, 0.95], [1, 1, 1]])]), width / 800,
        height / 600)
    K_tensor = torch.tensor(K, dtype=torch.float32)
    value, shapes = ramp_value(2, height, width)
    mirrored, _ = ramp_value(2, height, width, mirrored=True)
    with torch.no_grad():
        bev = sampled_bev(view_transformer, value, shapes, K_tensor, (height, width))
        bev_flipped = sampled_bev(view_transformer, mirrored, shapes, flip_intrinsics(K_tensor, width), (height, width))
    # Cells all of whose pillar points lie between the outermost cell centres of every level, in both views.
    points = pillar_points(view_transformer.query_grid, heights).reshape(-1, 3).double().numpy()
    last = np.array([[s * (w - 1) + 0.5, s * (h - 1) + 0.5] for s, (h, w) in zip(STRIDES, shapes.tolist())])
    interior = np.ones(len(points), dtype=bool)
    for k in K:
        uv = project_to_image(k, points)
        for pixel in (uv, uv * [-1, 1] + [width, 0]):
            interior &= np.all((pixel >= 0.5) & (pixel <= last.min(0)), axis=1)
    interior = torch.from_numpy(interior.reshape(-1, len(heights)).all(-1).reshape(view_transformer.query_grid.shape))
    assert interior.sum() > 200
    scale = bev.abs().max().item()
    # Compared on the original's cells: flip_bev maps the flipped view's cell X - 1 - j onto cell j.
    torch.testing.assert_close(flip_bev(bev_flipped)[..., interior], bev[..., interior], rtol=0, atol=1e-5 * scale)
    # Content that is the same in every column is consistent on every cell, the image's border cells included.
    constant = torch.ones_like(value)
    with torch.no_grad():
        bev = sampled_bev(view_transformer, constant, shapes, K_tensor, (height, width))
        bev_flipped = sampled_bev(view_transformer, constant, shapes, flip_intrinsics(K_tensor, width), (height, width))
    torch.testing.assert_close(bev_flipped, flip_bev(bev), rtol=1e-5, atol=1e-5)


def test_pillar_pixels_keep_full_precision_under_autocast() -> None:
    # bfloat16 has 8 mantissa bits: a half-precision projection would misplace pixels by up to ~3 px at u = 800.
    points = pillar_points(BEVGrid().with_resolution(0.5), HEIGHTS)
    K = torch.as_tensor(NUSCENES_K, dtype=torch.float32)[None]
    pixels, visible = project_pillar_points(points, K, IMG_SHAPE)
    with torch.autocast('cpu', dtype=torch.bfloat16):
        autocast_pixels, autocast_visible = project_pillar_points(points, K, IMG_SHAPE)
    assert autocast_pixels.dtype == torch.float32
    torch.testing.assert_close(autocast_pixels, pixels)
    assert torch.equal(autocast_visible, visible)


def test_points_behind_the_camera_or_outside_the_image_are_masked() -> None:
    grid = BEVGrid(x_min=-8.0, x_max=8.0, z_min=-4.0, z_max=4.0, resolution=1.0)
    K = torch.tensor([[[200.0, 0.0, 400.0], [0.0, 200.0, 300.0], [0.0, 0.0, 1.0]]])
    points = pillar_points(grid, (0.5, ))
    _, visible = project_pillar_points(points, K, IMG_SHAPE)
    x, y, z = points[:, 0].unbind(-1)
    u, v = 200 * x / z + 400, 200 * y / z + 300
    naively_inside = (u >= 0) & (u <= 800) & (v >= 0) & (v <= 600)
    behind = z < 0
    assert (behind & naively_inside).any()  # dividing by a negative depth alone would let these in
    assert not visible[0, behind, 0].any()
    assert torch.equal(visible[0, :, 0], ~behind & naively_inside)
    assert (~behind & ~naively_inside).any() and (visible[0, :, 0]).any()


def test_cross_attention_leaves_unseen_queries_alone_and_ignores_masked_points() -> None:
    torch.manual_seed(0)
    attention = PillarCrossAttention(
        embed_dims=16, num_heads=2, num_levels=2, num_points=2, num_pillar_points=3, dropout=0.0).eval()
    shapes = torch.tensor([[8, 10], [4, 5]])
    value = torch.randn(2, 100, 16)
    query, query_pos = torch.randn(2, 6, 16), torch.randn(2, 6, 16)
    reference = torch.rand(2, 6, 3, 2, 2)  # B x N x D x L x 2
    visible = torch.rand(2, 6, 3) > 0.4
    visible[0, 1] = False
    visible[1, 4] = True
    arguments = dict(spatial_shapes=shapes, level_start_index=torch.tensor([0, 80]))
    output = attention(query, query_pos, value, reference, visible, **arguments)
    torch.testing.assert_close(output[0, 1], query[0, 1])
    assert not torch.allclose(output[1, 4], query[1, 4])
    moved = torch.where(visible[..., None, None], reference, torch.rand_like(reference))
    torch.testing.assert_close(attention(query, query_pos, value, moved, visible, **arguments), output)


def small_view_transformer(**kwargs) -> BEVFormerViewTransformer:
    config = dict(
        type='BEVFormerViewTransformer',
        in_channels=16,
        num_levels=3,
        embed_dims=32,
        num_heads=2,
        num_layers=2,
        query_resolution=1.0,
        feedforward_channels=64)
    config.update(kwargs)
    return MODELS.build(config)


def small_inputs(batch_size: int = 2):
    # 96 x 128 input, FPN strides 8, 16, 32.
    features = [torch.randn(batch_size, 16, 96 // s, 128 // s, requires_grad=True) for s in (8, 16, 32)]
    K = torch.as_tensor(scale_intrinsics(NUSCENES_K, 128 / 800, 96 / 600), dtype=torch.float32)
    cam2img = K[None].repeat(batch_size, 1, 1)
    cam2img[1::2] = flip_intrinsics(cam2img[1::2], 128)
    return features, cam2img, (96, 128)


def test_output_shape_and_gradients_reach_queries_and_image_features() -> None:
    torch.manual_seed(0)
    view_transformer = small_view_transformer()
    features, cam2img, img_shape = small_inputs()
    bev = view_transformer(features, cam2img, img_shape)
    assert bev.shape == (2, 64, 98, 100)
    (bev**2).mean().backward()
    assert view_transformer.bev_queries.weight.grad.abs().sum() > 0
    assert all(feature.grad.abs().sum() > 0 for feature in features)
    offsets = view_transformer.layers[0].cross_attention.deformable_attention.sampling_offsets
    assert offsets.weight.grad.abs().sum() > 0


def test_gradient_checkpointing_gives_the_same_output_and_gradients() -> None:
    features, cam2img, img_shape = small_inputs()
    results, saved_bytes = [], []
    for with_cp in (False, True):
        torch.manual_seed(0)
        view_transformer = small_view_transformer(with_cp=with_cp)
        torch.manual_seed(1)  # the same dropout masks, recomputed identically under checkpointing
        saved = []

        def pack(tensor: torch.Tensor) -> torch.Tensor:
            saved.append(tensor.numel() * tensor.element_size())
            return tensor

        with torch.autograd.graph.saved_tensors_hooks(pack, lambda tensor: tensor):
            bev = view_transformer(features, cam2img, img_shape)
        saved_bytes.append(sum(saved))
        (bev**2).mean().backward()
        results.append((bev.detach(), view_transformer.bev_queries.weight.grad, features[0].grad.clone()))
        for feature in features:
            feature.grad = None
    for plain, checkpointed in zip(*results):
        torch.testing.assert_close(checkpointed, plain)
    assert saved_bytes[1] < saved_bytes[0] / 2  # the layers' activations are not kept


def test_full_resolution_queries_give_the_feature_grid_directly() -> None:
    view_transformer = small_view_transformer(query_resolution=None, num_layers=1).eval()
    features, cam2img, img_shape = small_inputs(batch_size=1)
    assert view_transformer.query_grid.shape == (98, 100)
    with torch.no_grad():
        assert view_transformer(features, cam2img, img_shape).shape == (1, 64, 98, 100)


def test_each_sample_is_transformed_with_its_own_intrinsics() -> None:
    # Samples see different numbers of pillar points (another focal length); batching must not mix them.
    torch.manual_seed(0)
    view_transformer = small_view_transformer().eval()
    features, cam2img, img_shape = small_inputs()
    cam2img[1, :2, :2] *= 1.3
    shapes = torch.tensor([feature.shape[-2:] for feature in features])
    _, visible = view_transformer.reference_points(cam2img, img_shape, shapes)
    assert visible[0].sum() != visible[1].sum()
    with torch.no_grad():
        batched = view_transformer(features, cam2img, img_shape)
        for b in range(2):
            alone = view_transformer([f[b:b + 1] for f in features], cam2img[b:b + 1], img_shape)
            torch.testing.assert_close(batched[b:b + 1], alone, atol=1e-5, rtol=1e-5)


def test_runs_under_mixed_precision_autocast() -> None:
    # AMP training (AmpOptimWrapper) mixes half- and single-precision tensors inside the attention.
    view_transformer = small_view_transformer()
    features, cam2img, img_shape = small_inputs()
    with torch.autocast('cpu', dtype=torch.bfloat16):
        bev = view_transformer(features, cam2img, img_shape)
    assert bev.shape == (2, 64, 98, 100) and torch.isfinite(bev.float()).all()
    bev.float().mean().backward()
    assert view_transformer.bev_queries.weight.grad is not None


def test_bad_inputs_are_named() -> None:
    view_transformer = small_view_transformer()
    features, cam2img, img_shape = small_inputs()
    with pytest.raises(ValueError, match='num_levels=3'):
        view_transformer(features[:2], cam2img, img_shape)
    with pytest.raises(ValueError, match='FPN level 1'):
        view_transformer([features[0], features[1][:, :8], features[2]], cam2img, img_shape)
    with pytest.raises(ValueError, match='cam2img must be B x 3 x 3'):
        view_transformer(features, cam2img[:, :2], img_shape)
    with pytest.raises(ValueError, match='cam2img must be B x 3 x 3'):
        view_transformer(features, cam2img[0], img_shape)
    with pytest.raises(ValueError, match='1 matrices for a batch of 2'):
        view_transformer(features, cam2img[:1], img_shape)
    with pytest.raises(ValueError, match='embed_dims'):
        small_view_transformer(embed_dims=30, num_heads=4)
    with pytest.raises(ValueError, match='one stride per level'):
        small_view_transformer(strides=(8, 16))
    with pytest.raises(ValueError, match='cannot have stride 4'):  # features of strides 8 to 32 called 4 to 16
        small_view_transformer(strides=(4, 8, 16))(features, cam2img, img_shape)


def view_transformer_owners(node, path: str = 'model') -> list:
    """``(path, dict)`` of every segmentor config (a dict with a ``view_transformer``) inside ``node``."""
    owners = [(path, node)] if isinstance(node, dict) and 'view_transformer' in node else []
    children = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, child in children:
        owners += view_transformer_owners(child, f'{path}.{key}')
    return owners


def test_every_method_and_ablation_config_takes_the_bevformer_view_transformer() -> None:
    # Swapping in configs/_base_/models/bevformer-vt.py (full or CPU size, chosen by the FPN width) must
    # fit every method's segmentor: the neck's channels and levels are what the VT is built for.
    from pathlib import Path

    from projects.SemiBEVSeg.semibevseg.engine import load_config
    root = Path(__file__).resolve().parents[3]
    fragment = load_config(str(root / 'configs/_base_/models/bevformer-vt.py'))
    by_width = {
        cfg['in_channels']: cfg
        for cfg in (fragment.bevformer_view_transformer, fragment.bevformer_view_transformer_cpu)
    }
    # Every runnable config: fragments under any _base_ folder hold no model of their own.
    configs = sorted(path for path in (root / 'configs').glob('[!_]*/**/*.py') if '_base_' not in path.parts)
    assert len(configs) > 40
    checked = 0
    for config in configs:
        for path, segmentor in view_transformer_owners(load_config(str(config)).model):
            neck = segmentor['neck']
            swapped = by_width.get(neck['out_channels'])
            assert swapped is not None, f'{config}: {path}.neck.out_channels={neck["out_channels"]}'
            assert swapped['num_levels'] == neck['num_outs'], f'{config}: {path}.neck.num_outs'
            assert segmentor['view_transformer']['out_channels'] == swapped['out_channels'] == 64
            checked += 1
    assert checked >= len(configs)
