"""The images and lidar of the synthetic world agree with its tables and map, read through the devkit.

Everything is checked from the outside (devkit boxes, calibrations, ego poses and map polygons, plus a
small independent ray/box test here), so a sign, axis or frame error in the renderer or lidar fails.
"""
from typing import Dict, List, Tuple

import numpy as np
import pytest
import shapely
from nuscenes.eval.detection.utils import category_to_detection_name
from nuscenes.map_expansion.map_api import NuScenesMap
from nuscenes.nuscenes import NuScenes
from nuscenes.utils.data_classes import Box, LidarPointCloud
from nuscenes.utils.geometry_utils import points_in_box
from PIL import Image
from pyquaternion import Quaternion
from shapely.geometry import Polygon
from shapely.ops import unary_union

from projects.SemiBEVSeg.semibevseg.datasets.synthetic import (DETECTION_CLASS_COLOURS, GROUND_COLOURS,
                                                               UNMAPPED_CATEGORY_COLOURS, box_colour)


@pytest.fixture(scope='module')
def nusc(synthetic_dataroot: str) -> NuScenes:
    return NuScenes(version='v1.0-mini', dataroot=synthetic_dataroot, verbose=False)


def _sensor_to_global(nusc: NuScenes, sample_data: dict) -> np.ndarray:
    calibration = nusc.get('calibrated_sensor', sample_data['calibrated_sensor_token'])
    pose = nusc.get('ego_pose', sample_data['ego_pose_token'])
    matrices = []
    for record in (pose, calibration):
        matrix = np.eye(4)
        matrix[:3, :3] = Quaternion(record['rotation']).rotation_matrix
        matrix[:3, 3] = record['translation']
        matrices.append(matrix)
    return matrices[0] @ matrices[1]


def _first_hit(origin: np.ndarray, directions: np.ndarray, boxes: List[Box]) -> Tuple[np.ndarray, np.ndarray]:
    """Independent slab test: nearest box index (-1 none) and ray parameter for each ray."""
    best_t = np.full(len(directions), np.inf)
    best = np.full(len(directions), -1)
    for index, box in enumerate(boxes):
        axes = box.rotation_matrix
        local_origin = (origin - box.center) @ axes
        local_dirs = directions @ axes
        half = np.array([box.wlh[1], box.wlh[0], box.wlh[2]]) / 2
        with np.errstate(divide='ignore', invalid='ignore'):
            t1, t2 = (-half - local_origin) / local_dirs, (half - local_origin) / local_dirs
        near, far = np.minimum(t1, t2).max(axis=1), np.maximum(t1, t2).min(axis=1)
        hit = (near <= far) & (near > 0) & (near < best_t)
        best_t[hit], best[hit] = near[hit], index
    return best, best_t


Palette = Dict[str, Tuple[int, int, int]]  # name -> RGB


def _nearest_palette_entry(pixel: np.ndarray, palette: Palette, scale_range: Tuple[float, float] = (0.15, 1.1)) -> str:
    """Palette entry that best explains a pixel: least residual after the best brightness scale in range."""
    best_name, best_residual = '', np.inf
    for name, colour in palette.items():
        colour = np.asarray(colour, dtype=np.float64)
        scale = np.clip(pixel @ colour / (colour @ colour), *scale_range)
        residual = np.linalg.norm(pixel - scale * colour)
        if residual < best_residual:
            best_name, best_residual = name, residual
    return best_name


def _distance_to_segment(point: np.ndarray, start: np.ndarray, end: np.ndarray) -> float:
    fraction = np.clip((point - start) @ (end - start) / ((end - start) @ (end - start)), 0.0, 1.0)
    return float(np.linalg.norm(point - start - fraction * (end - start)))


def _camera_records(nusc: NuScenes) -> List[dict]:
    return [record for record in nusc.sample_data if record['sensor_modality'] == 'camera']


def test_visible_box_centres_project_onto_their_class_colour(nusc: NuScenes) -> None:
    palette = {
        **{
            f'box:{name}': colour
            for name, colour in DETECTION_CLASS_COLOURS.items()
        },
        **{
            f'box:{name}': colour
            for name, colour in UNMAPPED_CATEGORY_COLOURS.items()
        },
        **{
            f'ground:{name}': colour
            for name, colour in GROUND_COLOURS.items()
        }
    }
    checked, checked_classes, wrong = 0, set(), []
    for record in _camera_records(nusc):
        camera_to_global = _sensor_to_global(nusc, record)
        K = np.asarray(nusc.get('calibrated_sensor', record['calibrated_sensor_token'])['camera_intrinsic'])
        image = np.asarray(Image.open(nusc.get_sample_data_path(record['token'])).convert('RGB'), dtype=np.float64)
        boxes = nusc.get_boxes(record['token'])
        origin = camera_to_global[:3, 3]
        for index, box in enumerate(boxes):
            centre_camera = np.linalg.inv(camera_to_global) @ np.append(box.center, 1.0)
            if centre_camera[2] < 1.0:
                continue
            u, v, w = K @ centre_camera[:3]
            u, v = u / w, v / w
            if not (4 <= u < 1596 and 4 <= v < 896):
                continue
            # Only where the box itself is the first surface for every ray within 3 px of its centre's image.
            offsets = np.array([[du, dv, 0.0] for du in (-3, 0, 3) for dv in (-3, 0, 3)])
            rays = (np.array([u, v, 1.0]) + offsets) @ np.linalg.inv(K).T @ camera_to_global[:3, :3].T
            owner, _ = _first_hit(origin, rays, boxes)
            if np.any(owner != index):
                continue
            pixel = np.median(image[int(v) - 1:int(v) + 2, int(u) - 1:int(u) + 2].reshape(-1, 3), axis=0)
            detection_name = category_to_detection_name(box.name)
            expected = f'box:{detection_name or box.name}'
            assert palette[expected] == box_colour(box.name)
            checked += 1
            checked_classes.add(expected)
            if _nearest_palette_entry(pixel, palette) != expected:
                wrong.append((record['channel'], box.name, (round(u), round(v)), pixel.tolist()))
    assert checked >= 100 and len(checked_classes) >= 12, (checked, checked_classes)
    assert not wrong, wrong


def _layer_unions(nusc_map: NuScenesMap) -> Dict[str, shapely.Geometry]:
    unions = {}
    for layer in ('drivable_area', 'ped_crossing', 'walkway', 'carpark_area'):
        records = getattr(nusc_map, layer)
        tokens = records[0]['polygon_tokens'] if layer == 'drivable_area' else [r['polygon_token'] for r in records]
        unions[layer] = unary_union([nusc_map.extract_polygon(token) for token in tokens])
        shapely.prepare(unions[layer])
    return unions


def _expected_ground_layers(layers: Dict[str, shapely.Geometry], x: np.ndarray, y: np.ndarray,
                            margin: float) -> List[Tuple[str, set]]:
    """Map layer and the surfaces allowed at points at least ``margin`` from any layer boundary (else empty)."""
    points = shapely.points(x, y)
    inside = {layer: shapely.contains(geometry, points) for layer, geometry in layers.items()}
    near_edge = np.zeros(len(x), dtype=bool)
    for geometry in layers.values():
        near_edge |= shapely.dwithin(geometry.boundary, points, margin)
    expected = []
    for i in range(len(x)):
        if near_edge[i]:
            expected.append(('', set()))
        elif inside['ped_crossing'][i]:
            expected.append(('ped_crossing', {'ground:crossing_stripe', 'ground:lane_marking', 'ground:road'}))
        elif inside['carpark_area'][i]:
            expected.append(('carpark_area', {'ground:carpark'}))
        elif inside['drivable_area'][i]:
            expected.append(('drivable_area', {'ground:road', 'ground:lane_marking', 'ground:crossing_stripe'}))
        elif inside['walkway'][i]:
            expected.append(('walkway', {'ground:walkway'}))
        else:
            expected.append(('background', {'ground:background'}))
    return expected


def test_ground_pixels_show_the_map_layer_under_them(nusc: NuScenes, synthetic_dataroot: str) -> None:
    palette = {f'ground:{name}': colour for name, colour in GROUND_COLOURS.items()}
    road, paint = np.asarray(GROUND_COLOURS['road'], float), np.asarray(GROUND_COLOURS['lane_marking'], float)
    maps = {}
    counts: Dict[str, int] = {}
    wrong = []
    for record in _camera_records(nusc):
        sample = nusc.get('sample', record['sample_token'])
        if sample['prev']:  # first keyframe of each scene: 12 images
            continue
        location = nusc.get('log', nusc.get('scene', sample['scene_token'])['log_token'])['location']
        if location not in maps:
            maps[location] = _layer_unions(NuScenesMap(dataroot=synthetic_dataroot, map_name=location))
        camera_to_global = _sensor_to_global(nusc, record)
        K = np.asarray(nusc.get('calibrated_sensor', record['calibrated_sensor_token'])['camera_intrinsic'])
        image = np.asarray(Image.open(nusc.get_sample_data_path(record['token'])).convert('RGB'), dtype=np.float64)
        rows, cols = np.meshgrid(np.arange(455, 900, 12), np.arange(6, 1600, 12), indexing='ij')
        rows, cols = rows.ravel(), cols.ravel()
        # Ray through the centre of pixel (row, col): continuous coordinates (col + 0.5, row + 0.5).
        pixels = np.stack([cols + 0.5, rows + 0.5, np.ones(len(rows))], axis=1)
        directions = (pixels @ np.linalg.inv(K).T) @ camera_to_global[:3, :3].T
        origin = camera_to_global[:3, 3]
        t_ground = np.where(directions[:, 2] < 0, -origin[2] / np.minimum(directions[:, 2], -1e-9), np.inf)
        hit_box, t_box = _first_hit(origin, directions, nusc.get_boxes(record['token']))
        ground_point = origin + t_ground[:, None] * directions
        distance = np.linalg.norm(ground_point[:, :2] - origin[:2], axis=1)
        keep = np.isfinite(t_ground) & (t_box > t_ground) & (distance < 15.0)
        expected = _expected_ground_layers(maps[location], ground_point[keep, 0], ground_point[keep, 1], margin=0.5)
        for row, col, (layer, allowed) in zip(rows[keep], cols[keep], expected):
            if not allowed:
                continue
            pixel = np.median(image[row - 1:row + 2, col - 1:col + 2].reshape(-1, 3), axis=0)
            found = _nearest_palette_entry(pixel, palette, scale_range=(0.85, 1.15))  # ground is unshaded
            if 'ground:road' in allowed and _distance_to_segment(pixel, road, paint) < 15.0:
                found = 'ground:road'  # thin white paint (not in the map) blurred into the asphalt
            counts[layer] = counts.get(layer, 0) + 1
            if found not in allowed:
                wrong.append((record['channel'], int(row), int(col), sorted(allowed), found, pixel.tolist()))
    # Every kind of surface is seen and each pixel shows the layer the map puts under it.
    assert {'drivable_area', 'walkway', 'background'} <= set(counts), counts
    assert len(wrong) <= 0.002 * sum(counts.values()), (counts, wrong[:20])


def test_lidar_points_lie_on_the_ground_or_on_boxes(nusc: NuScenes) -> None:
    for record in nusc.sample_data:
        if record['channel'] != 'LIDAR_TOP':
            continue
        cloud = LidarPointCloud.from_file(nusc.get_sample_data_path(record['token']))
        lidar_to_global = _sensor_to_global(nusc, record)
        points = lidar_to_global[:3, :3] @ cloud.points[:3] + lidar_to_global[:3, 3:4]
        on_ground = np.abs(points[2]) < 2e-3
        on_box = np.zeros(points.shape[1], dtype=bool)
        sample = nusc.get('sample', record['sample_token'])
        for annotation_token in sample['anns']:
            annotation = nusc.get('sample_annotation', annotation_token)
            box = nusc.get_box(annotation_token)
            box.wlh = box.wlh + 0.01  # surface points, up to float32 rounding
            inside = points_in_box(box, points) & ~on_ground
            on_box |= inside
            # Box returns within 2 mm of the ground count as ground here.
            assert 0 <= annotation['num_lidar_pts'] - inside.sum() <= 0.01 * annotation['num_lidar_pts'] + 2
        assert np.all(on_ground | on_box), points[:, ~(on_ground | on_box)].T[:5]
        assert on_box.sum() > 200 and on_ground.sum() > 10000
        # The ground seen from the sensor is 1.84 m below it, as mounted.
        assert np.median(cloud.points[2][on_ground]) == pytest.approx(-1.84, abs=0.05)


def test_boxes_never_overlap_each_other_or_the_ego(nusc: NuScenes) -> None:
    for sample in nusc.sample:
        footprints = [Polygon(nusc.get_box(token).bottom_corners()[:2].T) for token in sample['anns']]
        lidar = nusc.get('sample_data', sample['data']['LIDAR_TOP'])
        ego = nusc.get('ego_pose', lidar['ego_pose_token'])
        ego_box = Box(ego['translation'], [1.9, 4.7, 1.6], Quaternion(ego['rotation']))
        footprints.append(Polygon(ego_box.bottom_corners()[:2].T))
        for i, footprint in enumerate(footprints):
            assert footprint.is_valid and footprint.area > 0.1
            for other in footprints[i + 1:]:
                assert footprint.intersection(other).area < 1e-6
