"""Converted labels of the synthetic world against the world's own geometry.

The world (layout polygons, object boxes, rig calibrations, ego poses) is rebuilt from its config, and
every camera keyframe's BEV map is rasterised directly: the centre of each cell, put on the camera's x-z
plane and carried into the map frame with the world's camera pose, is tested against the world's
polygons and box footprints (shapely point-in-polygon). This path shares nothing with the converter
(no tables, quaternions, devkit or scan-line fill), so a sign, axis, half-cell or off-by-one mistake in
the converter shows up as a mismatch.
"""
import json
import os.path as osp
from typing import Dict, Iterator, List, Sequence, Tuple

import cv2
import numpy as np
import pytest
import shapely
from conftest import SYNTHETIC_TEST_WORLD, link_dataroot
from nuscenes.eval.detection.utils import category_to_detection_name
from shapely.geometry import MultiPoint

from projects.SemiBEVSeg.semibevseg.datasets.converters import (BEVLabelRenderer, CameraLabelInputs, MapLayerGeometry,
                                                                camera_label_inputs, convert_nuscenes)
from projects.SemiBEVSeg.semibevseg.datasets.synthetic import SyntheticWorld, WorldConfig
from projects.SemiBEVSeg.semibevseg.datasets.synthetic.lidar import MAX_RANGE_M
from projects.SemiBEVSeg.semibevseg.datasets.synthetic.sensors import CAMERA_CHANNELS, LIDAR_TRANSLATION
from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES, BEVGrid, decode_bev_label, project_to_image

GRID = BEVGrid()


@pytest.fixture(scope='module')
def world() -> SyntheticWorld:
    return SyntheticWorld(WorldConfig(**SYNTHETIC_TEST_WORLD))


def camera_samples(world: SyntheticWorld, data_root: str) -> Iterator[Tuple[dict, np.ndarray, np.ndarray, int, int]]:
    """Every converted camera keyframe with the world's own pose and K: ``(item, T, K, scene, keyframe)``."""
    by_file = {
        world.filename(scene, keyframe, channel): (scene, keyframe, channel)
        for scene in range(world.config.num_scenes)
        for keyframe in range(world.config.samples_per_scene)
        for channel in CAMERA_CHANNELS
    }
    for split in ('train', 'val'):
        with open(osp.join(data_root, f'semibevseg_infos_{split}.json')) as stream:
            for item in json.load(stream)['data_list']:
                scene, keyframe, channel = by_file[item['img_path']]
                calibration = world.calibrations[scene][CAMERA_CHANNELS.index(channel)]
                cam_to_map = world.ego_to_map(scene, keyframe) @ calibration.sensor_to_ego
                yield item, cam_to_map, calibration.intrinsics, scene, keyframe


def cell_points_in_map(cam_to_map: np.ndarray, x: np.ndarray, z: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Map-frame x, y of camera-frame BEV points ``(x, 0, z)`` (PON: the BEV plane is the camera x-z plane)."""
    points = np.stack([x, np.zeros_like(x), z, np.ones_like(x)], axis=-1) @ cam_to_map.T
    return points[..., 0], points[..., 1]


_LAYER_GEOMETRY: Dict[str, list] = {}


def layer_geometries(world: SyntheticWorld, location: str) -> list:
    """The four map layers of a location as prepared shapely geometries (MAP_LAYERS order)."""
    if location not in _LAYER_GEOMETRY:
        layout = world.layouts[location]
        layers = [
            layout.drivable_area,
            shapely.union_all([c.polygon for c in layout.crossings]),
            shapely.union_all(layout.walkways),
            shapely.union_all(layout.carparks)
        ]
        for layer in layers:
            shapely.prepare(layer)
        _LAYER_GEOMETRY[location] = layers
    return _LAYER_GEOMETRY[location]


def direct_labels(world: SyntheticWorld, cam_to_map: np.ndarray, location: str, boxes: Sequence[Tuple[str, object]],
                  x: np.ndarray, z: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """``14 x Z x X`` class masks and ``Z x X`` unmapped-box mask by point-in-polygon at ``(x, z)``.

    Args:
        boxes: ``(category name, map-frame box)`` pairs.
    """
    map_x, map_y = cell_points_in_map(cam_to_map, x, z)
    masks = np.zeros((len(BEV_CLASSES), ) + x.shape, dtype=bool)
    for channel, geometry in enumerate(layer_geometries(world, location)):
        masks[channel] = shapely.contains_xy(geometry, map_x, map_y)
    unmapped = np.zeros(x.shape, dtype=bool)
    for category, box in boxes:
        corners = box.corners()[:, :2]
        near = ((map_x >= corners[:, 0].min()) & (map_x <= corners[:, 0].max()) & (map_y >= corners[:, 1].min())
                & (map_y <= corners[:, 1].max()))
        if not near.any():
            continue
        inside = np.zeros(x.shape, dtype=bool)
        inside[near] = shapely.contains_xy(MultiPoint(corners).convex_hull, map_x[near], map_y[near])
        name = category_to_detection_name(category)
        if name is None:
            unmapped |= inside
        else:
            masks[BEV_CLASSES.index(name)] |= inside
    return masks, unmapped


def keyframe_boxes(world: SyntheticWorld, scene: int, keyframe: int) -> List[Tuple[str, object]]:
    indices, boxes, _ = world.boxes_at(scene, keyframe)
    return [(world.scenes[scene].objects[index].category, box) for index, box in zip(indices, boxes)]


@pytest.fixture(scope='module')
def direct_maps(world) -> Dict[Tuple[str, str], Tuple[np.ndarray, np.ndarray]]:
    """Direct rasterisations per (image path, sampling): 'centre' (exact protocol) and 'corner' (PON)."""
    cache = {}

    def lookup(item: dict, cam_to_map: np.ndarray, scene: int, keyframe: int, sampling: str):
        key = (item['img_path'], sampling)
        if key not in cache:
            x, z = GRID.cell_centres() if sampling == 'centre' else corner_points()
            boxes = keyframe_boxes(world, scene, keyframe)
            cache[key] = direct_labels(world, cam_to_map, world.locations[scene], boxes, x, z)
        return cache[key]

    return lookup


def corner_points() -> Tuple[np.ndarray, np.ndarray]:
    """PON's sample points: the near-left corner of each cell."""
    z, x = np.meshgrid(
        GRID.z_min + np.arange(GRID.num_rows) * GRID.resolution,
        GRID.x_min + np.arange(GRID.num_cols) * GRID.resolution,
        indexing='ij')
    return x, z


def read_label(data_root: str, item: dict) -> Tuple[np.ndarray, np.ndarray]:
    packed = cv2.imread(osp.join(data_root, item['label_path']), cv2.IMREAD_UNCHANGED)
    assert packed.dtype == np.uint16 and packed.shape == GRID.shape
    return decode_bev_label(packed)


def test_every_layer_and_class_matches_direct_rasterisation(converted_synthetic: dict, world, direct_maps) -> None:
    root = converted_synthetic['data_root']
    intersection = np.zeros(len(BEV_CLASSES))
    union = np.zeros(len(BEV_CLASSES))
    num_cameras = 0
    for item, cam_to_map, K, scene, keyframe in camera_samples(world, root):
        labels, valid = read_label(root, item)
        expected, unmapped = direct_maps(item, cam_to_map, scene, keyframe, 'centre')
        intersection += (labels & expected & valid).sum(axis=(1, 2))
        union += ((labels | expected) & valid).sum(axis=(1, 2))
        # Boxes of categories outside the 10 detection classes only ever make cells invalid.
        assert not valid[unmapped].any(), item['sample_data_token']
        num_cameras += 1
    assert num_cameras == 6 * SYNTHETIC_TEST_WORLD['num_scenes'] * SYNTHETIC_TEST_WORLD['samples_per_scene']
    # The tiny world's cameras see most classes (its car parks lie far off; virtual cameras cover the rest).
    assert (union > 0).sum() >= 10, dict(zip(BEV_CLASSES, union))
    iou = intersection[union > 0] / union[union > 0]
    assert iou.min() >= 0.99, dict(zip(np.array(BEV_CLASSES)[union > 0], iou.round(4)))


def test_cells_outside_the_field_of_view_are_invalid(converted_synthetic: dict, world) -> None:
    root = converted_synthetic['data_root']
    x, z = GRID.cell_centres()
    points = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    num_outside = num_inside = num_valid = 0
    for item, _, K, _, _ in camera_samples(world, root):
        _, valid = read_label(root, item)
        u = project_to_image(K, points)[:, 0].reshape(GRID.shape)
        outside = (u < 0) | (u > item['img_width'])
        assert not valid[outside].any(), item['sample_data_token']
        num_outside += outside.sum()
        num_inside += (~outside).sum()
        num_valid += valid.sum()
    # Not everything is invalid: inside the field of view, cells the lidar reaches keep their labels.
    assert num_outside > 0 and num_valid > 0.1 * num_inside


def test_ground_right_behind_a_tall_box_is_invalid(converted_synthetic: dict, world) -> None:
    """A box shadows the ground behind it from the lidar: beams grazing its top come down only beyond
    ``far * h_lidar / (h_lidar - h)``, past the lidar's 80 m range for the boxes checked here, so the
    ground just behind the box (seen from the camera) gets no return at or beyond its depth and must be
    occluded. Checked on the central third of each box's angular extent, for boxes 8-35 m away (small
    lidar-camera parallax) with no other object behind them in that direction (it would return points)."""
    root = converted_synthetic['data_root']
    x, z = GRID.cell_centres()
    ratio = x / z
    num_checked = 0
    for item, cam_to_map, K, scene, keyframe in camera_samples(world, root):
        _, valid = read_label(root, item)
        map_to_cam = np.linalg.inv(cam_to_map)
        boxes = world.boxes_at(scene, keyframe)[1]
        extents = []  # per box: camera-frame (min ratio, max ratio, min depth, max depth)
        for box in boxes:
            camera = np.c_[box.corners(), np.ones(8)] @ map_to_cam.T
            ratios = camera[:, 0] / np.where(camera[:, 2] > 0.1, camera[:, 2], np.nan)
            extents.append((np.nanmin(ratios), np.nanmax(ratios), camera[:, 2].min(),
                            camera[:, 2].max()) if np.isfinite(ratios).all() else None)
        for index, box in enumerate(boxes):
            if extents[index] is None:
                continue
            low, high, near, far = extents[index]
            height, lidar_height = 2 * box.half_extents[2], LIDAR_TRANSLATION[2]
            shadow_end = far * lidar_height / (lidar_height - height) if height < lidar_height else np.inf
            if near < 8 or far > 35 or shadow_end < 1.2 * MAX_RANGE_M:
                continue
            if any(other is not None and j != index and other[3] > far and other[0] < high and other[1] > low
                   for j, other in enumerate(extents)):
                continue
            # Central third, less one ray bin (res / z_max) on each side: a bin reaching past the box's
            # edge may hold returns from beside it.
            bin_width = GRID.resolution / GRID.z_max
            low, high = low + (high - low) / 3 + bin_width, high - (high - low) / 3 - bin_width
            if high <= low:
                continue
            u = K[0, 0] * np.array([low, high]) + K[0, 2]
            if u.min() < 0 or u.max() > item['img_width']:
                continue
            behind = (ratio >= low) & (ratio <= high) & (z > far + 0.5) & (z < far + 3)
            assert not valid[behind].any(), (item['sample_data_token'], box.centre)
            num_checked += behind.sum()
    assert num_checked > 50


@pytest.fixture(scope='module')
def converted_pon(synthetic_dataroot: str, tmp_path_factory: pytest.TempPathFactory) -> str:
    root = link_dataroot(synthetic_dataroot, str(tmp_path_factory.mktemp('converted-pon')))
    convert_nuscenes(root, 'v1.0-mini', root, protocol='pon-convex', progress=False)
    return root


def test_convex_switch_over_fills_non_convex_polygons(converted_pon: str, converted_synthetic: dict, world,
                                                      direct_maps) -> None:
    """PON's convex fill covers cells outside a non-convex polygon but inside its convex hull."""
    exact_root = converted_synthetic['data_root']
    over_fill = {'exact': 0, 'pon-convex': 0}
    area = 0
    for item, cam_to_map, _, scene, keyframe in camera_samples(world, exact_root):
        # PON samples cells at their corners: compare each protocol with the geometry at its own points.
        for protocol, root, sampling in (('exact', exact_root, 'centre'), ('pon-convex', converted_pon, 'corner')):
            labels, valid = read_label(root, item)
            expected, _ = direct_maps(item, cam_to_map, scene, keyframe, sampling)
            over_fill[protocol] += (labels[0] & ~expected[0] & valid).sum()
            area += (expected[0] & valid).sum() if protocol == 'exact' else 0
    # The world's drivable area (a union of crossing roads, with car-park driveways) is not convex.
    assert over_fill['pon-convex'] > 0.02 * area, (over_fill, area)
    assert over_fill['exact'] < 0.001 * area, (over_fill, area)


def look_at_pose(target_xy: np.ndarray,
                 direction_xy: np.ndarray,
                 distance: float = 15.0,
                 height: float = 1.5) -> np.ndarray:
    """4 x 4 camera -> map pose of a level camera ``distance`` m before ``target_xy``, looking along
    ``direction_xy``."""
    forward = np.array([direction_xy[0], direction_xy[1], 0.0]) / np.linalg.norm(direction_xy)
    down = np.array([0.0, 0.0, -1.0])
    right = np.cross(down, forward)  # camera x = y cross z
    pose = np.eye(4)
    pose[:3, :3] = np.stack([right, down, forward], axis=1)
    pose[:3, 3] = np.r_[np.asarray(target_xy) - distance * forward[:2], height]
    return pose


def test_labels_of_virtual_cameras_looking_at_every_class(converted_synthetic: dict, world) -> None:
    """The per-camera renderer takes an explicit pose and K: a virtual camera aimed at one object or
    polygon of each class (car parks and buses included) gets exactly the direct rasterisation."""
    from nuscenes import NuScenes
    root = converted_synthetic['data_root']
    nusc = NuScenes('v1.0-mini', root, verbose=False)
    scene_index = 0
    location = world.locations[scene_index]
    renderer = BEVLabelRenderer({location: MapLayerGeometry.from_dataroot(root, location)}, GRID)
    scene = next(s for s in nusc.scene if s['name'] == world.scene_name(scene_index))
    sample = nusc.get('sample', scene['first_sample_token'])
    inputs = camera_label_inputs(nusc, sample['data']['CAM_FRONT'])
    boxes = keyframe_boxes(world, scene_index, 0)
    ego_xy = world.scenes[scene_index].ego_xy[0]
    targets = {}
    for category, box in boxes:
        name = category_to_detection_name(category)
        if name is not None:
            targets.setdefault(name, box.centre[:2])
    for name, geometry in zip(BEV_CLASSES[:4], layer_geometries(world, location)):
        targets[name] = np.asarray(shapely.get_coordinates(geometry.representative_point())[0])
    assert set(targets) == set(BEV_CLASSES)
    K = inputs.cam2img
    x, z = GRID.cell_centres()
    for name, target in targets.items():
        direction = target - ego_xy if np.linalg.norm(target - ego_xy) > 1 else np.array([1.0, 0.0])
        pose = look_at_pose(target, direction)
        # A ring of far lidar returns around the virtual camera: nothing occluded, so every cell in the
        # field of view (and outside unmapped boxes) is compared.
        angles = np.linspace(-np.pi, np.pi, 20000, endpoint=False)
        far = np.stack([200 * np.cos(angles), np.zeros_like(angles), 200 * np.sin(angles), np.ones_like(angles)], 1)
        unoccluded = CameraLabelInputs(inputs.location, pose, K, inputs.image_width, inputs.box_footprints,
                                       inputs.box_channels, (far @ pose.T)[:, :3])
        labels, valid = decode_bev_label(renderer.render(unoccluded, cam_to_map=pose, cam2img=K))
        expected, unmapped = direct_labels(world, pose, location, boxes, x, z)
        assert not valid[unmapped].any()
        channel = BEV_CLASSES.index(name)
        union = ((labels[channel] | expected[channel]) & valid).sum()
        intersection = (labels[channel] & expected[channel] & valid).sum()
        assert union > 0, name
        assert intersection / union >= 0.99, (name, intersection, union)
        assert ((labels != expected) & valid).sum() <= 0.002 * valid.sum(), name
