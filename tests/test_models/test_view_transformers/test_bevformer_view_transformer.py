import numpy as np
import pytest
import torch
from mmcv.ops.multi_scale_deform_attn import multi_scale_deformable_attn_pytorch
from mmdet3d.registry import MODELS

from projects.SemiBEVSeg.semibevseg.models.view_transformers import BEVFormerViewTransformer
from projects.SemiBEVSeg.semibevseg.models.view_transformers.bevformer_layers import (
    PillarCrossAttention, pillar_points, project_pillar_points)
from projects.SemiBEVSeg.semibevseg.structures import (BEVGrid, flip_intrinsics, project_to_image,
                                                       scale_intrinsics)

IMG_SHAPE = (600, 800)  # H, W of the network input
# nuScenes CAM_FRONT intrinsics resized from 1600 x 900 to 800 x 600.
NUSCENES_K = scale_intrinsics(np.array([[1266.4, 0.0, 816.3], [0.0, 1266.4, 491.5], [0.0, 0.0, 1.0]]),
                              800 / 1600, 600 / 900)
HEIGHTS = (-2.0, 0.0, 1.5, 4.0)  # y down; 1.5 m is the ground under a camera mounted 1.5 m high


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
    reference, visible = project_pillar_points(pillar_points(grid, HEIGHTS), K, IMG_SHAPE)
    query = 8 * grid.num_cols + 50
    expected_u = 400.0 + 100.0 * 0.25 / 5.25
    for k, y in enumerate(HEIGHTS):
        expected_v = 300.0 + 100.0 * y / 5.25
        assert reference[0, query, k, 0] * 800 == pytest.approx(expected_u, abs=1e-3)
        assert reference[0, query, k, 1] * 600 == pytest.approx(expected_v, abs=1e-3)
        assert visible[0, query, k]


def test_every_pillar_point_back_projects_onto_its_cell_at_its_height() -> None:
    grid = BEVGrid().with_resolution(0.5)
    K = torch.as_tensor(NUSCENES_K, dtype=torch.float32)[None]
    reference, visible = project_pillar_points(pillar_points(grid, HEIGHTS), K, IMG_SHAPE)
    pixels = reference[0].double().numpy() * np.array([800.0, 600.0])  # N x D x 2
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


@pytest.mark.parametrize('stride', [8, 40])
def test_deformable_attention_reads_the_projected_pixel_on_every_level(stride: int) -> None:
    # A feature map holding its own pixel-centre coordinates u = s (j + 0.5), v = s (i + 0.5):
    # bilinear sampling at a reference point must return that point's pixel. (Strides that divide
    # 800 x 600, so that the level's stride is exactly img_shape / (H_l, W_l).)
    grid = BEVGrid().with_resolution(0.5)
    K = torch.as_tensor(NUSCENES_K, dtype=torch.float32)[None]
    reference, visible = project_pillar_points(pillar_points(grid, HEIGHTS), K, IMG_SHAPE)
    height, width = 600 // stride, 800 // stride
    v, u = torch.meshgrid((torch.arange(height) + 0.5) * stride, (torch.arange(width) + 0.5) * stride,
                          indexing='ij')
    coordinates = torch.stack([u, v])[None].double()  # 1 x 2 x H_l x W_l
    points = reference.reshape(1, -1, 2).double()
    pixels = points * torch.tensor([800.0, 600.0], dtype=torch.float64)
    interior = visible.reshape(1, -1) & (pixels[..., 0] > stride) & (pixels[..., 0] < 800 - stride) & \
        (pixels[..., 1] > stride) & (pixels[..., 1] < 600 - stride)
    sampled = sample_at(coordinates, points)
    torch.testing.assert_close(sampled[interior], pixels[interior], atol=1e-6, rtol=0)


def test_flipping_image_and_K_moves_each_reference_point_to_the_mirrored_pixel_of_the_mirrored_cell() -> None:
    grid = BEVGrid().with_resolution(0.5)
    K = torch.as_tensor(NUSCENES_K, dtype=torch.float32)[None]
    points = pillar_points(grid, HEIGHTS)
    reference, visible = project_pillar_points(points, K, IMG_SHAPE)
    flipped_reference, flipped_visible = project_pillar_points(points, flip_intrinsics(K, 800), IMG_SHAPE)
    shape = (grid.num_rows, grid.num_cols, len(HEIGHTS))
    reference, visible = reference.reshape(*shape, 2), visible.reshape(shape)
    # Cell column j -> X - 1 - j; pixel u -> W - u, v unchanged.
    mirrored = flipped_reference.reshape(*shape, 2).flip(1)
    torch.testing.assert_close(mirrored[..., 0] * 800, 800 - reference[..., 0] * 800, atol=2e-3, rtol=0)
    torch.testing.assert_close(mirrored[..., 1], reference[..., 1], atol=1e-6, rtol=0)
    assert torch.equal(flipped_visible.reshape(shape).flip(1), visible)

    # The flipped image read at the mirrored cell's points gives what the original gives at the cell.
    image = torch.rand(1, 3, 75, 100)
    original = sample_at(image, reference.reshape(1, -1, 2))
    from_flip = sample_at(image.flip(-1), mirrored.reshape(1, -1, 2))
    torch.testing.assert_close(from_flip[0, visible.reshape(-1)], original[0, visible.reshape(-1)],
                               atol=1e-4, rtol=0)


def test_points_behind_the_camera_or_outside_the_image_are_masked() -> None:
    grid = BEVGrid(x_min=-8.0, x_max=8.0, z_min=-4.0, z_max=4.0, resolution=1.0)
    K = torch.tensor([[[200.0, 0.0, 400.0], [0.0, 200.0, 300.0], [0.0, 0.0, 1.0]]])
    points = pillar_points(grid, (0.5,))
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
    attention = PillarCrossAttention(embed_dims=16, num_heads=2, num_levels=2, num_points=2,
                                     num_pillar_points=3, dropout=0.0).eval()
    shapes = torch.tensor([[8, 10], [4, 5]])
    value = torch.randn(2, 100, 16)
    query, query_pos = torch.randn(2, 6, 16), torch.randn(2, 6, 16)
    reference = torch.rand(2, 6, 3, 2)
    visible = torch.rand(2, 6, 3) > 0.4
    visible[0, 1] = False
    visible[1, 4] = True
    arguments = dict(spatial_shapes=shapes, level_start_index=torch.tensor([0, 80]))
    output = attention(query, query_pos, value, reference, visible, **arguments)
    torch.testing.assert_close(output[0, 1], query[0, 1])
    assert not torch.allclose(output[1, 4], query[1, 4])
    moved = torch.where(visible[..., None], reference, torch.rand_like(reference))
    torch.testing.assert_close(attention(query, query_pos, value, moved, visible, **arguments), output)


def small_view_transformer(**kwargs) -> BEVFormerViewTransformer:
    config = dict(type='BEVFormerViewTransformer', in_channels=16, num_levels=3, embed_dims=32, num_heads=2,
                  num_layers=2, query_resolution=1.0, feedforward_channels=64)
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
    (bev ** 2).mean().backward()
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
        (bev ** 2).mean().backward()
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
    _, visible = view_transformer.reference_points(cam2img, img_shape)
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
    by_width = {cfg['in_channels']: cfg for cfg in (fragment.bevformer_view_transformer,
                                                    fragment.bevformer_view_transformer_cpu)}
    configs = sorted((root / 'configs').glob('[!_]*/**/*.py'))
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
