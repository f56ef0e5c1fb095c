"""Conjoint rotation: the image warp, the label rotation and the camera yaw must be one geometry."""
import math
import os.path as osp

import cv2
import numpy as np
import pytest

from projects.SemiBEVSeg.semibevseg.datasets.transforms.conjoint_rotation import (ConjointRotation, rescale_homography,
                                                                                  rotate_bev_label, warp_image_by_yaw)
from projects.SemiBEVSeg.semibevseg.structures import BEVGrid, project_to_image, yaw_homography, yaw_rotation

# nuScenes CAM_FRONT resized to 800 x 600.
K = np.array([[633.2, 0.0, 408.15], [0.0, 844.27, 327.67], [0.0, 0.0, 1.0]])
HEIGHT, WIDTH = 600, 800
GRID = BEVGrid()
CAMERA_HEIGHT = 1.5  # ground plane at y = 1.5 m (camera y points down)


def coordinate_image() -> np.ndarray:
    """H x W x 3 float32 image whose channels 0, 1 hold each pixel centre's own ``(u, v)`` (i + 0.5).

    Bilinear interpolation reproduces a linear function exactly, so a warped coordinate image reads,
    at every output pixel, the continuous source coordinate the warp took it from.
    """
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH] + 0.5
    return np.stack([u, v, np.zeros_like(u)], -1).astype(np.float32)


def sample_bilinear(img: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Value of ``img`` at a continuous pixel coordinate (centres at i + 0.5), interior points only."""
    col, row = point[0] - 0.5, point[1] - 0.5
    c0, r0 = int(np.floor(col)), int(np.floor(row))
    fc, fr = col - c0, row - r0
    top = (1 - fc) * img[r0, c0] + fc * img[r0, c0 + 1]
    bottom = (1 - fc) * img[r0 + 1, c0] + fc * img[r0 + 1, c0 + 1]
    return (1 - fr) * top + fr * bottom


# cv2 interpolates with 1/32-pixel fixed-point weights: up to 1/64 px of error on a correct warp, while
# warping with cv2's integer pixel centres instead of the project's continuous ones errs by 0.07-0.23 px.
WARP_TOLERANCE = 0.02


def disc_label(centre_xz: np.ndarray, radius: float) -> np.ndarray:
    """``1 x Z x X`` mask of the cells whose centres lie within ``radius`` of a ground point."""
    x, z = GRID.cell_centres()
    return (np.hypot(x - centre_xz[0], z - centre_xz[1]) <= radius)[None]


def mask_centroid(mask: np.ndarray) -> np.ndarray:
    x, z = GRID.cell_centres()
    return np.array([x[mask].mean(), z[mask].mean()])


def rotated_once(results: dict, alpha_max: float = 35.0, seed: int = 3, **kwargs) -> dict:
    np.random.seed(seed)
    return ConjointRotation(alpha_max=alpha_max, prob=1.0, **kwargs)(results)


@pytest.mark.parametrize('seed', [0, 1, 2, 5])
def test_ground_point_pixel_moves_by_the_yaw_homography(seed: int) -> None:
    ground_point = np.array([1.0, CAMERA_HEIGHT, 14.0])
    pixel = project_to_image(K, ground_point[None])[0]
    # 25 degrees keeps the point in view of the yawed camera (half field of view ~32 degrees).
    results = rotated_once(dict(img=coordinate_image(), cam2img=K.copy()), alpha_max=25.0, seed=seed)
    alpha = results['conjoint_rotation_angle']
    assert 0 < abs(alpha) <= math.radians(25)
    homography = results['conjoint_rotation_homography']
    np.testing.assert_allclose(homography, yaw_homography(K, alpha))
    mapped = homography @ np.r_[pixel, 1.0]
    rotated_pixel = mapped[:2] / mapped[2]
    # The same pixel is where the yawed camera sees the ground point: image warp == camera rotation.
    np.testing.assert_allclose(rotated_pixel, project_to_image(K, (yaw_rotation(alpha) @ ground_point)[None])[0])
    assert 10 < rotated_pixel[0] < WIDTH - 10
    # The rotated image at H1 p shows what the original showed at p.
    np.testing.assert_allclose(sample_bilinear(results['img'], rotated_pixel)[:2], pixel, atol=WARP_TOLERANCE)
    np.testing.assert_array_equal(results['cam2img'], K)


@pytest.mark.parametrize('alpha_degrees', [-30.0, -5.0, 5.0, 30.0])
def test_every_rotated_pixel_comes_from_the_inverse_homography(alpha_degrees: float) -> None:
    alpha = math.radians(alpha_degrees)
    warped, homography = warp_image_by_yaw(coordinate_image(), K, alpha)
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH] + 0.5
    source = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(homography).T
    source = source[..., :2] / source[..., 2:]
    inside = ((source[..., 0] > 1) & (source[..., 0] < WIDTH - 1) & (source[..., 1] > 1)
              & (source[..., 1] < HEIGHT - 1))
    assert inside.mean() > 0.5
    np.testing.assert_allclose(warped[..., :2][inside], source[inside], atol=WARP_TOLERANCE)


@pytest.mark.parametrize('seed', [0, 1, 2, 5])
def test_ground_point_cell_moves_by_the_yaw_rotation(seed: int) -> None:
    ground_xz = np.array([2.625, 14.125])  # a cell centre
    labels = np.repeat(disc_label(ground_xz, 3.0), 14, axis=0)
    labels[1:] = False
    valid = np.ones(GRID.shape, dtype=bool)
    results = rotated_once(
        dict(
            img=np.zeros((HEIGHT, WIDTH, 3), np.uint8),
            cam2img=K.copy(),
            gt_bev_seg=labels,
            gt_bev_valid=valid,
            is_labeled=True),
        seed=seed)
    alpha = results['conjoint_rotation_angle']
    rotated_xz = yaw_rotation(alpha)[np.ix_([0, 2], [0, 2])] @ ground_xz
    rotated = results['gt_bev_seg']
    assert rotated.dtype == bool and rotated.shape == labels.shape and not rotated[1:].any()
    # A half-cell (0.125 m) or one-cell centre error, or a wrong sign, moves the centroid far beyond this.
    np.testing.assert_allclose(mask_centroid(rotated[0]), rotated_xz, atol=0.03)
    direct = disc_label(rotated_xz, 3.0)[0]
    iou = (direct & rotated[0]).sum() / (direct | rotated[0]).sum()
    assert iou >= 0.9


def test_cells_from_outside_the_grid_become_invalid() -> None:
    labels = np.ones((14, *GRID.shape), dtype=bool)
    valid = np.ones(GRID.shape, dtype=bool)
    alpha = math.radians(30)
    rotated_labels, rotated_valid = rotate_bev_label(labels, valid, alpha, GRID)
    x, z = GRID.cell_centres()
    source = np.stack([x.ravel(), np.zeros(x.size), z.ravel()]).T @ yaw_rotation(alpha)  # R^T p'
    inside = ((source[:, 0] > GRID.x_min) & (source[:, 0] < GRID.x_max) & (source[:, 2] > GRID.z_min)
              & (source[:, 2] < GRID.z_max)).reshape(GRID.shape)
    np.testing.assert_array_equal(rotated_valid, inside)
    np.testing.assert_array_equal(rotated_labels, np.broadcast_to(inside, labels.shape))
    # The far-left corner comes from beyond z_max for a camera yawed right; a near centre cell stays.
    assert not rotated_valid[-1, 0] and rotated_valid[10, GRID.num_cols // 2]


def test_invalid_cells_rotate_with_the_label() -> None:
    labels = np.zeros((14, *GRID.shape), dtype=bool)
    x, z = GRID.cell_centres()
    valid = x > 0  # only the right half was seen
    alpha = math.radians(-20)
    _, rotated_valid = rotate_bev_label(labels, valid, alpha, GRID)
    source = np.stack([x, np.zeros_like(x), z], -1) @ yaw_rotation(alpha)  # R^T p' per cell
    inside = ((source[..., 0] > GRID.x_min) & (source[..., 0] < GRID.x_max) & (source[..., 2] > GRID.z_min)
              & (source[..., 2] < GRID.z_max))
    away_from_edges = inside & (np.abs(source[..., 0]) > 0.2)  # nearest sampling decides on the edge itself
    np.testing.assert_array_equal(rotated_valid[away_from_edges], source[..., 0][away_from_edges] > 0)
    assert not rotated_valid[~inside].any()


def test_unlabeled_samples_get_the_image_warp_only() -> None:
    img = np.full((HEIGHT, WIDTH, 3), 7, np.uint8)
    img[:, WIDTH // 2:] = 200
    results = rotated_once(dict(img=img, cam2img=K.copy(), is_labeled=False))
    assert 'gt_bev_seg' not in results and 'gt_bev_valid' not in results
    assert results['img'].shape == img.shape and results['img'].dtype == np.uint8
    assert not np.array_equal(results['img'], img)


def test_not_sampled_means_no_work_and_an_identity_record() -> None:
    img = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
    labels = np.zeros((14, *GRID.shape), dtype=bool)
    valid = np.ones(GRID.shape, dtype=bool)
    results = ConjointRotation(prob=0.0)(dict(img=img, cam2img=K, gt_bev_seg=labels, gt_bev_valid=valid))
    assert results['img'] is img and results['gt_bev_seg'] is labels and results['gt_bev_valid'] is valid
    assert results['conjoint_rotation_angle'] == 0.0
    np.testing.assert_array_equal(results['conjoint_rotation_homography'], np.eye(3))


def test_angles_are_uniform_within_alpha_max_with_probability_p() -> None:
    np.random.seed(0)
    transform = ConjointRotation(alpha_max=20.0, prob=0.5)
    img = np.zeros((8, 8, 3), np.uint8)
    small_K = np.array([[10.0, 0, 4], [0, 10, 4], [0, 0, 1]])
    angles = np.array([transform(dict(img=img, cam2img=small_K))['conjoint_rotation_angle'] for _ in range(400)])
    rotated = angles[angles != 0]
    assert 150 < rotated.size < 250
    assert np.abs(rotated).max() <= math.radians(20) and (rotated > 0).sum() > 50 and (rotated < 0).sum() > 50


@pytest.mark.parametrize('border_mode', ['replicate', 'zero', 'reflect'])
def test_border_modes_fill_pixels_from_outside_the_view(border_mode: str) -> None:
    # Value = 100 + 10 * column index, so the fill reveals which source column was used.
    img = np.repeat((100.0 + 10.0 * np.arange(WIDTH, dtype=np.float32))[None, :, None], HEIGHT, axis=0)
    alpha = math.radians(-25)  # camera yawed left: the left image border comes from outside the view
    warped, homography = warp_image_by_yaw(img, K, alpha, border_mode)
    out_pixel = np.array([3.5, 300.5])  # continuous centre of column 3, row 300
    source = np.linalg.solve(homography, np.r_[out_pixel, 1.0])
    source_u = source[0] / source[2]
    assert source_u < -10  # well outside the original image
    value = warped[300, 3, 0]
    source_column_cv2 = source_u - 0.5
    # cv2's BORDER_REFLECT maps column -k (integer centres) to k - 1.
    expected = {'replicate': 100.0, 'zero': 0.0, 'reflect': 100.0 + 10.0 * (-source_column_cv2 - 1)}
    assert value == pytest.approx(expected[border_mode], abs=10.0)


def test_bad_arguments_and_inputs_are_named() -> None:
    with pytest.raises(ValueError, match='border_mode'):
        ConjointRotation(border_mode='wrap')
    with pytest.raises(ValueError, match='prob'):
        ConjointRotation(prob=1.5)
    with pytest.raises(ValueError, match='alpha_max'):
        ConjointRotation(alpha_max=120)
    img = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
    with pytest.raises(KeyError, match='gt_bev_seg'):
        rotated_once(dict(img=img, cam2img=K, is_labeled=True, img_path='a.jpg'))
    with pytest.raises(ValueError, match='gt_bev_valid'):
        rotated_once(
            dict(img=img, cam2img=K, gt_bev_seg=np.zeros((14, 98, 100), bool), gt_bev_valid=np.ones((98, 100), bool)))
    with pytest.raises(ValueError, match='cam2img of b.jpg'):
        rotated_once(dict(img=img, cam2img=np.diag([0.0, 1.0, 1.0]), img_path='b.jpg'))


# ---------------------------------------------------------------------------------------- synthetic world
@pytest.fixture(scope='module')
def synthetic_world():
    from conftest import SYNTHETIC_TEST_WORLD

    from projects.SemiBEVSeg.semibevseg.datasets.synthetic import SyntheticWorld, WorldConfig
    return SyntheticWorld(WorldConfig(**SYNTHETIC_TEST_WORLD))


def test_conjoint_rotation_matches_the_world_seen_by_a_yawed_camera(converted_synthetic: dict, synthetic_world) -> None:
    """Rotate every converted camera keyframe (image and label) and re-render the same world with the
    camera yawed by the drawn angle: the synthetic renderer for the image, the converter's per-camera
    label renderer (explicit pose) for the label."""
    import json

    from nuscenes import NuScenes

    from projects.SemiBEVSeg.semibevseg.datasets.converters import (BEVLabelRenderer, MapLayerGeometry,
                                                                    camera_label_inputs)
    from projects.SemiBEVSeg.semibevseg.datasets.synthetic.renderer import CameraRays, render_camera
    from projects.SemiBEVSeg.semibevseg.datasets.synthetic.sensors import CAMERA_CHANNELS
    from projects.SemiBEVSeg.semibevseg.structures import decode_bev_label

    root = converted_synthetic['data_root']
    nusc = NuScenes('v1.0-mini', root, verbose=False)
    world = synthetic_world
    keyframes = {
        world.filename(scene, keyframe, channel): (scene, keyframe, channel)
        for scene in range(world.config.num_scenes)
        for keyframe in range(world.config.samples_per_scene)
        for channel in CAMERA_CHANNELS
    }
    renderers = {}
    counts = {'rotated': np.zeros((2, 14)), 'wrong_sign': np.zeros((2, 14))}
    image_errors = []
    items = []
    for info in ('train_info', 'val_info'):
        with open(converted_synthetic[info]) as stream:
            items += json.load(stream)['data_list']
    for index, item in enumerate(items):
        scene, keyframe, channel = keyframes[item['img_path']]
        calibration = world.calibrations[scene][CAMERA_CHANNELS.index(channel)]
        cam_to_map = world.ego_to_map(scene, keyframe) @ calibration.sensor_to_ego
        K = np.asarray(item['cam2img'])
        np.testing.assert_allclose(K, calibration.intrinsics)
        _, boxes, colours = world.boxes_at(scene, keyframe)
        ground = world.grounds[world.locations[scene]]
        rays = CameraRays(K, item['img_width'], item['img_height'], 0.5)
        labels, valid = decode_bev_label(cv2.imread(osp.join(root, item['label_path']), cv2.IMREAD_UNCHANGED))
        results = rotated_once(
            dict(
                img=render_camera(rays, cam_to_map, ground, boxes, colours),
                cam2img=K,
                gt_bev_seg=labels,
                gt_bev_valid=valid,
                is_labeled=True),
            seed=index)
        alpha = results['conjoint_rotation_angle']
        yaw = np.eye(4)
        yaw[:3, :3] = yaw_rotation(alpha)
        yawed_pose = cam_to_map @ np.linalg.inv(yaw)  # p_yawed = R p_original
        # Image: compare where the rotated image has original content (H1^-1 of the pixel is inside).
        yawed_img = render_camera(rays, yawed_pose, ground, boxes, colours).astype(np.float32)
        v, u = np.mgrid[0:item['img_height'], 0:item['img_width']] + 0.5
        source = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(results['conjoint_rotation_homography']).T
        source = source[..., :2] / source[..., 2:]
        seen = ((source[..., 0] > 2) & (source[..., 0] < item['img_width'] - 2) & (source[..., 1] > 2)
                & (source[..., 1] < item['img_height'] - 2))
        image_errors.append(np.abs(results['img'].astype(np.float32) - yawed_img).mean(-1)[seen])
        # Label: the converter's renderer for the same keyframe with the yawed pose.
        inputs = camera_label_inputs(nusc, item['sample_data_token'])
        if inputs.location not in renderers:
            renderers[inputs.location] = BEVLabelRenderer(
                {inputs.location: MapLayerGeometry.from_dataroot(root, inputs.location)}, GRID)
        yawed_labels, yawed_valid = decode_bev_label(renderers[inputs.location].render(inputs, cam_to_map=yawed_pose))
        for name, (rotated, rotated_valid) in (('rotated', (results['gt_bev_seg'], results['gt_bev_valid'])),
                                               ('wrong_sign', rotate_bev_label(labels, valid, -alpha, GRID))):
            both = (rotated_valid & yawed_valid)[None]
            counts[name] += [((rotated & yawed_labels) & both).sum((1, 2)), ((rotated | yawed_labels) & both).sum(
                (1, 2))]
    errors = np.concatenate(image_errors)
    # Bilinear warping against a fresh render: about one grey level on average.
    assert errors.mean() < 2.0 and (errors < 10).mean() > 0.97
    intersection, union = counts['rotated']
    # Nearest resampling of a label sampled at 0.25 m cell centres misplaces a class boundary by up to half
    # a cell, which caps the pooled IoU near 0.98 (0.980 measured over this world's 36 camera keyframes,
    # walkway 0.96, cars 0.93); large areas agree better.
    assert intersection.sum() / union.sum() >= 0.975
    assert intersection[0] / union[0] >= 0.99  # drivable area alone
    wrong_intersection, wrong_union = counts['wrong_sign']
    assert wrong_intersection.sum() / wrong_union.sum() < 0.6  # the check tells the sign apart


# ---------------------------------------------------------------------------------- the configs' pipeline
CPU_SEMI_CONFIG = osp.join(
    osp.dirname(__file__), '..', '..', '..', 'configs', 'semibevseg',
    'semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')


def labeled_dataset_of_the_cpu_config(converted: dict, rotation_after_resize: bool = False, prob: float = 1.0):
    """The CPU semi config's labeled dataset on the converted world, every sample rotated (or none)."""
    from mmdet3d.registry import DATASETS
    from mmengine.registry import init_default_scope

    from projects.SemiBEVSeg.semibevseg.engine import load_config
    cfg = load_config(CPU_SEMI_CONFIG)
    init_default_scope('mmdet3d')
    dataset_cfg = dict(
        cfg.train_dataloader.dataset.datasets[0],
        data_root=converted['data_root'] + '/',
        ann_file=converted['labeled_info'])
    pipeline = [
        dict(step, prob=prob) if step['type'] == 'ConjointRotation' else step for step in dataset_cfg['pipeline']
    ]
    if rotation_after_resize:
        pipeline = [step for step in pipeline if step['type'] != 'ConjointRotation']
        pipeline.insert(-1, dict(cfg.conjoint_rotation, prob=prob))
    return DATASETS.build(dict(dataset_cfg, pipeline=pipeline))


def test_the_configs_rotate_the_full_resolution_image_and_record_its_homography(converted_synthetic: dict) -> None:
    dataset = labeled_dataset_of_the_cpu_config(converted_synthetic)
    assert [step.__class__.__name__ for step in dataset.pipeline.transforms].index('ConjointRotation') < \
        [step.__class__.__name__ for step in dataset.pipeline.transforms].index('Resize3D')
    np.random.seed(4)
    meta = dataset[0]['data_samples'].metainfo
    full_K = np.asarray(dataset.get_data_info(0)['cam2img'])
    network_K = np.asarray(meta['cam2img'])
    alpha = meta['conjoint_rotation_angle']
    assert alpha != 0.0
    full_shape, network_shape = tuple(meta['conjoint_rotation_img_shape']), tuple(meta['img_shape'][:2])
    assert full_shape == tuple(meta['ori_shape'][:2]) and network_shape == (300, 400) != full_shape
    homography = np.asarray(meta['conjoint_rotation_homography'])
    # Recorded in the pixels of the full-resolution image, with its K: a ground point's pixel there moves to
    # where the yawed camera sees the point.
    ground_point = np.array([1.0, CAMERA_HEIGHT, 14.0])
    rotated_point = yaw_rotation(alpha) @ ground_point
    for K_of_image, mapping in ((full_K, homography), (network_K,
                                                       rescale_homography(homography, full_shape, network_shape))):
        mapped = mapping @ np.r_[project_to_image(K_of_image, ground_point[None])[0], 1.0]
        np.testing.assert_allclose(
            mapped[:2] / mapped[2], project_to_image(K_of_image, rotated_point[None])[0], atol=1e-6)
    # The K of the network input is the resized one (Resize3D after the rotation scales it; the rotation
    # keeps it): a homography read in the wrong image's pixels is off by the resize factor.
    np.testing.assert_allclose(network_K[:2], full_K[:2] * np.array([[400 / 1600], [300 / 900]]))
    assert not np.allclose(rescale_homography(homography, full_shape, network_shape), homography)


def test_rotating_before_the_resize_matches_rotating_after_it(converted_synthetic: dict) -> None:
    import torch
    before = labeled_dataset_of_the_cpu_config(converted_synthetic)
    after = labeled_dataset_of_the_cpu_config(converted_synthetic, rotation_after_resize=True)
    plain = labeled_dataset_of_the_cpu_config(converted_synthetic, prob=0.0)
    order_errors, rotation_effects = [], []
    for index in range(len(before)):
        np.random.seed(index)  # the same angle for both orders
        rotated_first = before[index]
        np.random.seed(index)
        resized_first = after[index]
        unrotated = plain[index]
        meta, meta_after = rotated_first['data_samples'].metainfo, resized_first['data_samples'].metainfo
        assert meta['conjoint_rotation_angle'] == meta_after['conjoint_rotation_angle'] != 0.0
        # The label rotation does not depend on the image: identical.
        for key in ('label', 'valid'):
            assert torch.equal(
                getattr(rotated_first['data_samples'].gt_bev_seg, key),
                getattr(resized_first['data_samples'].gt_bev_seg, key))
        assert meta['cam2img'] == meta_after['cam2img']
        # Rotating after the resize is the warp by the recorded homography in the resized image's pixels.
        np.testing.assert_allclose(
            rescale_homography(
                np.asarray(meta['conjoint_rotation_homography']), meta['conjoint_rotation_img_shape'],
                meta['img_shape'][:2]),
            meta_after['conjoint_rotation_homography'],
            rtol=1e-9)
        first = rotated_first['inputs']['img'].numpy().astype(np.float32)
        order_errors.append(np.abs(first - resized_first['inputs']['img'].numpy()).mean(0).ravel())
        rotation_effects.append(np.abs(first - unrotated['inputs']['img'].numpy()).mean(0).ravel())
    # The images differ by interpolation only (bilinear at 1600 x 900 then the resize, against the resize then
    # bilinear at 400 x 300): well under a grey level on average, and far less than the rotation changes them.
    order_errors, rotation_effects = np.concatenate(order_errors), np.concatenate(rotation_effects)
    assert order_errors.mean() < 1.0 and (order_errors < 16).mean() > 0.98
    assert rotation_effects.mean() > 4 * order_errors.mean()
