"""The unmodified nuscenes-devkit loads the synthetic world: tables, linked lists, files, maps, split."""
import json
import os

import numpy as np
import pytest
from nuscenes.eval.detection.utils import category_to_detection_name
from nuscenes.map_expansion.map_api import NuScenesMap
from nuscenes.nuscenes import NuScenes
from PIL import Image
from pyquaternion import Quaternion

from projects.SemiBEVSeg.semibevseg.datasets.synthetic import SPLIT_FILENAME
from projects.SemiBEVSeg.semibevseg.structures import BOX_CLASSES

CAMERAS = ('CAM_FRONT', 'CAM_FRONT_RIGHT', 'CAM_FRONT_LEFT', 'CAM_BACK', 'CAM_BACK_LEFT', 'CAM_BACK_RIGHT')
NOMINAL_YAW_DEG = {
    'CAM_FRONT': 0,
    'CAM_FRONT_RIGHT': -55,
    'CAM_FRONT_LEFT': 55,
    'CAM_BACK': 180,
    'CAM_BACK_LEFT': 110,
    'CAM_BACK_RIGHT': -110
}


@pytest.fixture(scope='module')
def nusc(synthetic_dataroot: str) -> NuScenes:
    return NuScenes(version='v1.0-mini', dataroot=synthetic_dataroot, verbose=False)


def _chain(nusc: NuScenes, table: str, first: str) -> list:
    tokens, token = [], first
    while token:
        tokens.append(token)
        token = nusc.get(table, token)['next']
    return tokens


def test_every_table_is_loaded_and_linked(nusc: NuScenes) -> None:
    for table in nusc.table_names:
        assert len(getattr(nusc, table)) > 0, table
    assert len(nusc.scene) == 2 and len(nusc.sample) == 6
    for scene in nusc.scene:
        samples = _chain(nusc, 'sample', scene['first_sample_token'])
        assert len(samples) == scene['nbr_samples'] == 3
        assert samples[-1] == scene['last_sample_token']
        assert all(nusc.get('sample', s)['scene_token'] == scene['token'] for s in samples)
        timestamps = [nusc.get('sample', s)['timestamp'] for s in samples]
        assert timestamps == sorted(timestamps) and len(set(timestamps)) == 3
    for sample in nusc.sample:
        assert sorted(sample['data']) == sorted(CAMERAS + ('LIDAR_TOP', ))
        if sample['prev']:
            assert nusc.get('sample', sample['prev'])['next'] == sample['token']
    for instance in nusc.instance:
        annotations = _chain(nusc, 'sample_annotation', instance['first_annotation_token'])
        assert len(annotations) == instance['nbr_annotations']
        assert annotations[-1] == instance['last_annotation_token']
        assert all(nusc.get('sample_annotation', a)['instance_token'] == instance['token'] for a in annotations)
    for record in nusc.sample_data:
        if record['prev']:
            previous = nusc.get('sample_data', record['prev'])
            assert previous['next'] == record['token'] and previous['channel'] == record['channel']
    # Annotations sit on the ground and have a valid size and unit quaternion.
    for annotation in nusc.sample_annotation:
        width, length, height = annotation['size']
        assert min(width, length, height) > 0
        assert annotation['translation'][2] == pytest.approx(height / 2)
        assert np.linalg.norm(annotation['rotation']) == pytest.approx(1.0)


def test_sensor_files_exist_with_the_right_format(nusc: NuScenes) -> None:
    for record in nusc.sample_data:
        path, boxes, camera_intrinsic = nusc.get_sample_data(record['token'])
        assert os.path.isfile(path), path
        if record['sensor_modality'] == 'camera':
            with Image.open(path) as image:
                assert image.format == 'JPEG' and image.size == (1600, 900)
            assert np.asarray(camera_intrinsic).shape == (3, 3)
        else:
            assert path.endswith('.pcd.bin') and os.path.getsize(path) % (5 * 4) == 0
            points = np.fromfile(path, dtype=np.float32).reshape(-1, 5)
            assert len(points) > 10000
            assert set(np.unique(points[:, 4]).astype(int)) <= set(range(32))


def test_every_detection_class_and_unmapped_categories(nusc: NuScenes) -> None:
    for scene in nusc.scene:
        # Every scene, even at three keyframes, holds every class (the tiny test world relies on it).
        sample = nusc.get('sample', scene['first_sample_token'])
        names = {nusc.get('sample_annotation', a)['category_name'] for a in sample['anns']}
        detection = {category_to_detection_name(name) for name in names}
        assert set(BOX_CLASSES) <= detection, set(BOX_CLASSES) - detection
        unmapped = {name for name in names if category_to_detection_name(name) is None}
        assert {'animal', 'vehicle.emergency.police', 'movable_object.debris'} <= unmapped


def test_objects_move_along_the_road_and_the_ego_drives(nusc: NuScenes) -> None:
    moving = 0
    for instance in nusc.instance:
        annotations = [
            nusc.get('sample_annotation', a)
            for a in _chain(nusc, 'sample_annotation', instance['first_annotation_token'])
        ]
        if len(annotations) < 2:
            continue
        step = np.subtract(annotations[1]['translation'], annotations[0]['translation'])[:2]
        if np.linalg.norm(step) > 0.2:
            moving += 1
            heading = Quaternion(annotations[0]['rotation']).yaw_pitch_roll[0]
            # Objects move along their heading (forwards), never sideways.
            direction = np.array([np.cos(heading), np.sin(heading)])
            assert abs(step @ direction) / np.linalg.norm(step) > 0.95
    assert moving >= 5
    for scene in nusc.scene:
        first = nusc.get('sample', scene['first_sample_token'])
        last = nusc.get('sample', scene['last_sample_token'])
        poses = [
            nusc.get('ego_pose',
                     nusc.get('sample_data', s['data']['LIDAR_TOP'])['ego_pose_token']) for s in (first, last)
        ]
        assert np.linalg.norm(np.subtract(poses[1]['translation'], poses[0]['translation'])) > 4.0


def test_camera_calibrations_are_nuscenes_like(nusc: NuScenes) -> None:
    for record in nusc.calibrated_sensor:
        channel = nusc.get('sensor', record['sensor_token'])['channel']
        if channel == 'LIDAR_TOP':
            assert record['camera_intrinsic'] == []
            continue
        K = np.asarray(record['camera_intrinsic'])
        expected_focal = 809.0 if channel == 'CAM_BACK' else 1266.0
        assert K[0, 0] == pytest.approx(expected_focal, rel=0.02)
        assert abs(K[0, 2] - 800) < 30 and abs(K[1, 2] - 450) < 60
        assert 1.4 < record['translation'][2] < 1.7
        rotation = Quaternion(record['rotation']).rotation_matrix
        optical_axis = rotation[:, 2]  # camera z in the ego frame
        yaw = np.degrees(np.arctan2(optical_axis[1], optical_axis[0]))
        difference = (yaw - NOMINAL_YAW_DEG[channel] + 180) % 360 - 180
        assert abs(difference) < 1.0 and abs(optical_axis[2]) < 0.03


def _polygons(nusc_map: NuScenesMap, layer: str) -> list:
    records = getattr(nusc_map, layer)
    tokens = records[0]['polygon_tokens'] if layer == 'drivable_area' else [r['polygon_token'] for r in records]
    return [nusc_map.extract_polygon(token) for token in tokens]


def test_map_expansion_loads_with_holes_and_non_convex_polygons(nusc: NuScenes, synthetic_dataroot: str) -> None:
    locations = {log['location'] for log in nusc.log}
    assert len(locations) == 2
    for location in locations:
        nusc_map = NuScenesMap(dataroot=synthetic_dataroot, map_name=location)
        assert nusc_map.version >= '1.3'
        layers = {
            layer: _polygons(nusc_map, layer)
            for layer in ('drivable_area', 'ped_crossing', 'walkway', 'carpark_area')
        }
        for layer, polygons in layers.items():
            assert polygons and all(p.is_valid and p.area > 1.0 for p in polygons), layer
        for layer in ('drivable_area', 'walkway', 'carpark_area'):
            assert any(len(p.interiors) > 0 for p in layers[layer]), f'{layer} has no polygon with a hole'
            assert any(p.area < 0.97 * p.convex_hull.area for p in layers[layer]), f'{layer} is all convex'
        # Crossings lie on the drivable area; walkways beside it.
        drivable = layers['drivable_area'][0].union(layers['drivable_area'][1]) \
            if len(layers['drivable_area']) > 1 else layers['drivable_area'][0]
        for crossing in layers['ped_crossing']:
            assert crossing.difference(drivable).area < 0.01 * crossing.area
        for walkway in layers['walkway']:
            assert walkway.intersection(drivable).area < 0.01 * walkway.area
        # The devkit's own patch queries work on it.
        records = nusc_map.get_records_in_patch((250, 250, 500, 500), ['ped_crossing', 'walkway'])
        assert records['ped_crossing'] and records['walkway']
        semantic_prior = nusc.get('map', nusc.log[0]['map_token'])['mask']
        assert semantic_prior.mask().shape == (5000, 5000)


def test_split_file_covers_every_scene_once(nusc: NuScenes, synthetic_dataroot: str) -> None:
    with open(os.path.join(synthetic_dataroot, SPLIT_FILENAME)) as handle:
        split = json.load(handle)
    assert sorted(split) == ['train', 'val']
    assert len(split['train']) == 1 and len(split['val']) == 1
    assert sorted(split['train'] + split['val']) == sorted(scene['name'] for scene in nusc.scene)
