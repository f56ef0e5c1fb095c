"""The worked example of docs/add_view_transformer.md runs as written: it builds inside the CPU segmentor,
reads each cell's ground point where the network computed the feature (column ``j`` of a stride-``s`` level
at input pixel ``s j + 0.5``, structures.feature_centre_pixel), and is flip-equivariant on the features of
the flipped image (laid out at the true centres, not the flipped feature map) as the consistency loss
assumes."""
import importlib.util
import math
import re
import types
from pathlib import Path

import numpy as np
import pytest
import torch
from mmengine.config import Config
from mmengine.registry import init_default_scope

from projects.SemiBEVSeg.semibevseg.structures import feature_centre_pixel, flip_bev, flip_intrinsics, scale_intrinsics

REPO_ROOT = Path(__file__).resolve().parents[2]
DOC = REPO_ROOT / 'docs' / 'add_view_transformer.md'
CPU_CONFIG = REPO_ROOT / 'configs' / 'pon' / 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py'
VT_FIXTURES = REPO_ROOT / 'tests' / 'test_models' / 'test_view_transformers' / 'conftest.py'
K = torch.tensor([[316.6, 0.0, 204.1], [0.0, 422.1, 163.8], [0.0, 0.0, 1.0]])  # nuScenes front at 400 x 300
STRIDES = (8, 16, 32, 64, 128)  # FPN P3..P7
SIZES = [(300, 400), (600, 800)]  # neither divides every stride: levels have ceil(H / s) x ceil(W / s) cells


@pytest.fixture(scope='module')
def example_module() -> types.ModuleType:
    """Execute the doc's python block (the one after the 'executed by' marker) as a module."""
    text = DOC.read_text()
    marker = text.index('executed by tests/test_docs/test_add_view_transformer.py')
    block = re.search(r'```python\n(.*?)```', text[marker:], re.S)
    # Padded with the doc's preceding lines, so that tracebacks point at the doc's own line numbers.
    code = '\n' * text[:marker + block.start(1)].count('\n') + block.group(1)
    module = types.ModuleType('ground_plane_vt_doc_example')
    from mmdet3d.registry import MODELS
    if 'GroundPlaneViewTransformer' in MODELS.module_dict:  # a second import in the same session
        MODELS.module_dict.pop('GroundPlaneViewTransformer')
    exec(compile(code, str(DOC), 'exec'), module.__dict__)
    return module


@pytest.fixture(scope='module')
def centre_tap_pyramid():
    """The view-transformer tests' ResNet / FPN centre-tap stack (their conftest is out of this directory's
    reach, so it is loaded from its file): ``B x 1 x H x W`` image -> P3..P7."""
    spec = importlib.util.spec_from_file_location('view_transformer_test_fixtures', VT_FIXTURES)
    fixtures = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(fixtures)
    return fixtures._centre_tap_pyramid


def make_vt(example_module, level: int, in_channels: int, seed: int = 0):
    torch.manual_seed(seed)
    return example_module.GroundPlaneViewTransformer(
        in_channels=in_channels, camera_height=1.5, level=level, stride=STRIDES[level]).eval()


def ground_pixels(vt, K: np.ndarray):
    """``Z x X`` continuous pixels ``(u, v)`` of every cell's ground point, in float64."""
    x, z = vt.feature_grid.cell_centres()
    return K[0, 0] * x / z + K[0, 2], K[1, 1] * vt.camera_height / z + K[1, 2]


def test_example_builds_inside_the_cpu_segmentor(example_module) -> None:
    from mmdet3d.registry import MODELS
    init_default_scope('mmdet3d')
    cfg = Config.fromfile(str(CPU_CONFIG))
    cfg.model.view_transformer = dict(
        type='GroundPlaneViewTransformer',
        in_channels=128,
        camera_height=1.5,
        level=0,
        stride=8,
        bev_grid=cfg.bev_grid,
        feature_resolution=0.5,
        out_channels=64)
    model = MODELS.build(cfg.model).eval()
    imgs = torch.randn(2, 3, 300, 400)
    with torch.no_grad():
        out = model.forward_bev(imgs, K.expand(2, 3, 3), (300, 400))
    assert out['bev_feature'].shape == (2, 64, 98, 100)
    assert out['logits'].shape == (2, 14, 196, 200)


@pytest.mark.parametrize('level', range(3))
def test_each_cell_reads_the_pixel_its_ground_point_projects_to(example_module, level: int) -> None:
    vt = make_vt(example_module, level, in_channels=2)
    stride = STRIDES[level]
    height, width = 300, 400
    rows, cols = math.ceil(height / stride), math.ceil(width / stride)  # 38 x 50 at stride 8
    # A feature map holding the continuous pixel (u, v) at which the network computed each of its cells.
    u = feature_centre_pixel(torch.arange(cols, dtype=torch.float32), stride)
    v = feature_centre_pixel(torch.arange(rows, dtype=torch.float32), stride)
    feature = torch.stack([u.expand(rows, cols), v[:, None].expand(rows, cols)])[None]
    sampled = vt.sample_ground(feature, K[None], (height, width))[0].numpy()
    expected_u, expected_v = ground_pixels(vt, K.double().numpy())
    last_u, last_v = feature_centre_pixel(cols - 1, stride), feature_centre_pixel(rows - 1, stride)
    # Bilinear sampling reproduces a linear ramp exactly between the outermost feature centres.
    inside = (expected_u >= 0.5) & (expected_u <= last_u) & (expected_v >= 0.5) & (expected_v <= last_v)
    assert inside.sum() > 500
    np.testing.assert_allclose(sampled[0][inside], expected_u[inside], rtol=0, atol=1e-3)
    np.testing.assert_allclose(sampled[1][inside], expected_v[inside], rtol=0, atol=1e-3)
    # Inside the image, beyond the outermost centres (up to stride - 1 px at the right and bottom edges),
    # a cell reads the outermost computed column / row; outside the image it is zero.
    in_image = (expected_u >= 0) & (expected_u <= width) & (expected_v >= 0) & (expected_v <= height)
    right, bottom = in_image & (expected_u > last_u), in_image & (expected_v > last_v)
    assert right.sum() >= 1 and bottom.sum() >= 1 and (~in_image).sum() >= 1
    np.testing.assert_allclose(sampled[0][right], last_u, rtol=0, atol=1e-3)
    np.testing.assert_allclose(sampled[1][bottom], last_v, rtol=0, atol=1e-3)
    assert np.all(sampled[:, ~in_image] == 0)


@pytest.mark.parametrize('height, width', SIZES)
def test_a_dot_reaches_the_cell_whose_ground_point_projects_onto_it_on_every_level(example_module, centre_tap_pyramid,
                                                                                   height: int, width: int) -> None:
    for level, stride in enumerate(STRIDES):
        vt = make_vt(example_module, level, in_channels=1)
        row, column = math.ceil(height / stride) // 2, math.ceil(width / stride) // 2
        image = torch.zeros(1, 1, height, width)
        image[..., stride * row, stride * column] = 1  # pixel index (s i, s j): continuous (s j + .5, s i + .5)
        feature = centre_tap_pyramid(image)[level]
        assert feature.shape[-2:] == (math.ceil(height / stride), math.ceil(width / stride))
        assert torch.nonzero(feature[0, 0]).tolist() == [[row, column]]  # what the network computed, and where
        # A K that puts the ground point of one cell exactly on the dot.
        x, z = vt.feature_grid.cell_centres()
        cell = (z.shape[0] // 2, z.shape[1] // 3)
        focal = 0.8 * width
        u, v = feature_centre_pixel(column, stride), feature_centre_pixel(row, stride)
        K_dot = torch.tensor([[[focal, 0.0, u - focal * x[cell] / z[cell]],
                               [0.0, focal, v - focal * vt.camera_height / z[cell]], [0.0, 0.0, 1.0]]],
                             dtype=torch.float32)
        bev = vt.sample_ground(feature, K_dot, (height, width))[0, 0]
        assert np.unravel_index(int(bev.argmax()), bev.shape) == cell, f'stride {stride}'
        assert bev[cell].item() == pytest.approx(1.0, abs=1e-4), f'stride {stride}'


def ramp_levels(batch: int, channels: int, height: int, width: int, mirrored: bool = False) -> list:
    """FPN levels of a scene whose features are linear in the pixel, laid out where the network computes them.

    Channel ``c`` of sample ``b`` is ``a + b_u u / W + b_v v / H`` (fixed random coefficients) at column ``j``'s
    pixel ``u = s j + 0.5`` and row ``i``'s ``v = s i + 0.5``. ``mirrored`` gives the levels of the horizontally
    flipped image: its pixel ``u`` shows the original's ``W - u``.
    """
    generator = torch.Generator().manual_seed(0)
    offset, slope_u, slope_v = torch.randn(3, batch, channels, 1, 1, generator=generator, dtype=torch.float64)
    levels = []
    for stride in STRIDES:
        u = feature_centre_pixel(torch.arange(math.ceil(width / stride), dtype=torch.float64), stride)
        v = feature_centre_pixel(torch.arange(math.ceil(height / stride), dtype=torch.float64)[:, None], stride)
        u = width - u if mirrored else u
        levels.append((offset + slope_u * u / width + slope_v * v / height).float())
    return levels


@pytest.mark.parametrize('level', [0, 2])
@pytest.mark.parametrize('height, width', SIZES)
def test_the_flipped_images_features_and_flipped_k_give_the_flipped_bev_feature(example_module, level: int, height: int,
                                                                                width: int) -> None:
    vt = make_vt(example_module, level, in_channels=8)
    stride = STRIDES[level]
    K_np = scale_intrinsics(
        np.stack([K.double().numpy(),
                  K.double().numpy() * np.array([[0.9, 1, 1.06], [1, 1.1, 0.95], [1, 1, 1]])]), width / 400,
        height / 300)
    K_batch = torch.tensor(K_np, dtype=torch.float32)
    flipped_K = flip_intrinsics(K_batch, width)
    with torch.no_grad():
        levels = ramp_levels(2, 8, height, width)
        bev = vt(levels, K_batch, (height, width))
        bev_of_flipped = vt(ramp_levels(2, 8, height, width, mirrored=True), flipped_K, (height, width))
        # Column-constant content is consistent on every cell, the image's border cells included.
        constant = [torch.ones_like(feature) for feature in levels]
        torch.testing.assert_close(
            vt(constant, flipped_K, (height, width)),
            flip_bev(vt(constant, K_batch, (height, width))),
            rtol=1e-5,
            atol=1e-5)
        # The flipped feature map is not what the network computes on the flipped image (its column j holds
        # the original's W_l - 1 - j, computed at s (W_l - 1 - j) + 0.5, not at W - s j - 0.5): it must fail.
        bev_wrong = vt([feature.flip(-1) for feature in levels], flipped_K, (height, width))
    # Cells (of the original view) whose ground point lies between the outermost centres in both views.
    last_u = feature_centre_pixel(math.ceil(width / stride) - 1, stride)
    last_v = feature_centre_pixel(math.ceil(height / stride) - 1, stride)
    interior = np.ones(vt.feature_shape, dtype=bool)
    for K_b in K_np:
        u, v = ground_pixels(vt, K_b)
        interior &= ((u >= 0.5) & (u <= last_u) & (width - u >= 0.5) & (width - u <= last_u) & (v >= 0.5)
                     & (v <= last_v))
    assert interior.sum() > 500
    interior = torch.from_numpy(interior)
    scale = bev.abs().max().item()
    # Compared on the original's cells: flip_bev maps the flipped view's cell X - 1 - j onto cell j.
    torch.testing.assert_close(flip_bev(bev_of_flipped)[..., interior], bev[..., interior], rtol=0, atol=1e-5 * scale)
    assert (flip_bev(bev_wrong) - bev)[..., interior].abs().max() > 1e-3 * scale
