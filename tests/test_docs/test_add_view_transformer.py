"""The worked example of docs/add_view_transformer.md runs as written: it builds inside the CPU segmentor,
reads each cell's ground point at the right pixel, and is flip-equivariant as the consistency loss assumes."""
import re
import types
from pathlib import Path

import numpy as np
import pytest
import torch
from mmengine.config import Config
from mmengine.registry import init_default_scope

from projects.SemiBEVSeg.semibevseg.structures import flip_bev, flip_intrinsics

REPO_ROOT = Path(__file__).resolve().parents[2]
DOC = REPO_ROOT / 'docs' / 'add_view_transformer.md'
CPU_CONFIG = REPO_ROOT / 'configs' / 'pon' / 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py'
K = torch.tensor([[316.6, 0.0, 204.1], [0.0, 422.1, 163.8], [0.0, 0.0, 1.0]])  # nuScenes front at 400 x 300


@pytest.fixture(scope='module')
def example_module() -> types.ModuleType:
    """Execute the doc's python block (the one after the 'executed by' marker) as a module."""
    text = DOC.read_text()
    marker = text.index('executed by tests/test_docs/test_add_view_transformer.py')
    code = re.search(r'```python\n(.*?)```', text[marker:], re.S).group(1)
    module = types.ModuleType('ground_plane_vt_doc_example')
    from mmdet3d.registry import MODELS
    if 'GroundPlaneViewTransformer' in MODELS.module_dict:  # a second import in the same session
        MODELS.module_dict.pop('GroundPlaneViewTransformer')
    exec(compile(code, str(DOC), 'exec'), module.__dict__)
    return module


def test_example_builds_inside_the_cpu_segmentor(example_module) -> None:
    from mmdet3d.registry import MODELS
    init_default_scope('mmdet3d')
    cfg = Config.fromfile(str(CPU_CONFIG))
    cfg.model.view_transformer = dict(type='GroundPlaneViewTransformer', in_channels=128, camera_height=1.5,
                                      bev_grid=cfg.bev_grid, feature_resolution=0.5, out_channels=64)
    model = MODELS.build(cfg.model).eval()
    imgs = torch.randn(2, 3, 300, 400)
    with torch.no_grad():
        out = model.forward_bev(imgs, K.expand(2, 3, 3), (300, 400))
    assert out['bev_feature'].shape == (2, 64, 98, 100)
    assert out['logits'].shape == (2, 14, 196, 200)


def test_each_cell_reads_the_pixel_its_ground_point_projects_to(example_module) -> None:
    vt = example_module.GroundPlaneViewTransformer(in_channels=2, camera_height=1.5)
    height, width, stride = 304, 400, 8  # a whole number of stride-8 columns and rows
    rows, cols = height // stride, width // stride
    # A feature map holding its own continuous pixel coordinates (u, v) of each cell centre.
    u = stride * (torch.arange(cols) + 0.5)
    v = stride * (torch.arange(rows) + 0.5)
    feature = torch.stack([u.expand(rows, cols), v[:, None].expand(rows, cols)])[None]
    sampled = vt.sample_ground(feature, K[None], (height, width))[0].numpy()
    x, z = vt.feature_grid.cell_centres()
    expected_u = K[0, 0].item() * x / z + K[0, 2].item()
    expected_v = K[1, 1].item() * 1.5 / z + K[1, 2].item()
    # Bilinear sampling reproduces a linear ramp exactly between the outermost feature centres.
    inside = ((expected_u > stride / 2) & (expected_u < width - stride / 2) & (expected_v > stride / 2)
              & (expected_v < height - stride / 2))
    assert inside.sum() > 500
    np.testing.assert_allclose(sampled[0][inside], expected_u[inside], atol=1e-3)
    np.testing.assert_allclose(sampled[1][inside], expected_v[inside], atol=1e-3)


def test_flipping_features_and_k_flips_the_bev_feature(example_module) -> None:
    torch.manual_seed(0)
    vt = example_module.GroundPlaneViewTransformer(in_channels=8, camera_height=1.5).eval()
    height, width = 304, 400
    feature = torch.randn(1, 8, height // 8, width // 8)
    flipped_K = flip_intrinsics(K, width)
    bev = vt([feature], K[None], (height, width))
    bev_of_flipped = vt([torch.flip(feature, dims=(-1, ))], flipped_K[None], (height, width))
    torch.testing.assert_close(bev_of_flipped, flip_bev(bev), atol=1e-5, rtol=1e-5)
