"""The 13 nuScenes tables of a synthetic world, with consistent tokens and linked lists."""
from typing import Dict, List, Tuple

import numpy as np

from .catalog import ATTRIBUTES, CATEGORIES, VISIBILITIES
from .sensors import IMAGE_HEIGHT, IMAGE_WIDTH, LIDAR_CHANNEL
from .world import SyntheticWorld, sensor_channels
from .writer import make_token, matrix_quaternion, yaw_quaternion

# Per keyframe: indices of present objects, lidar returns on each, rays that would meet each unoccluded.
LidarStats = Dict[Tuple[int, int], Tuple[List[int], np.ndarray, np.ndarray]]


def map_filename(location: str) -> str:
    """Dataroot-relative semantic-prior image of a location."""
    return f'maps/{location}.png'


def _visibility_token(points: int, rays: int) -> str:
    """nuScenes visibility bin from the fraction of the box's unoccluded lidar rays that reach it."""
    fraction = points / rays if rays > 0 else 0.0
    for token, upper in (('1', 0.4), ('2', 0.6), ('3', 0.8)):
        if fraction < upper:
            return token
    return '4'


def _link(records: List[dict]) -> None:
    for previous, current in zip(records[:-1], records[1:]):
        previous['next'] = current['token']
        current['prev'] = previous['token']


def build_tables(world: SyntheticWorld, lidar_stats: LidarStats) -> Dict[str, List[dict]]:
    """All tables, keyed by table name.

    Args:
        world: The world.
        lidar_stats: Lidar statistics of every keyframe (for ``num_lidar_pts`` and visibility).
    """
    seed = world.seed

    def token(*parts: object) -> str:
        return make_token(seed, *parts)

    tables: Dict[str, List[dict]] = {
        name: []
        for name in ('attribute', 'calibrated_sensor', 'category', 'ego_pose', 'instance', 'log', 'map', 'sample',
                     'sample_annotation', 'sample_data', 'scene', 'sensor', 'visibility')
    }
    tables['category'] = [
        dict(token=token('category', name), name=name, description=description, index=index)
        for index, (name, description) in enumerate(CATEGORIES)
    ]
    tables['attribute'] = [
        dict(token=token('attribute', name), name=name, description=description) for name, description in ATTRIBUTES
    ]
    tables['visibility'] = [
        dict(token=vis_token, level=level, description=description) for vis_token, level, description in VISIBILITIES
    ]
    category_token = {record['name']: record['token'] for record in tables['category']}
    attribute_token = {record['name']: record['token'] for record in tables['attribute']}
    tables['sensor'] = [
        dict(
            token=token('sensor', channel), channel=channel, modality='lidar' if channel == LIDAR_CHANNEL else 'camera')
        for channel in sensor_channels()
    ]

    for location in dict.fromkeys(world.locations):
        tables['map'].append(
            dict(
                token=token('map', location),
                category='semantic_prior',
                filename=map_filename(location),
                log_tokens=[token('log', i) for i, loc in enumerate(world.locations) if loc == location]))

    for s, scene in enumerate(world.scenes):
        log_token = token('log', s)
        tables['log'].append(
            dict(
                token=log_token,
                logfile=world.log_name(s),
                vehicle='synthetic',
                date_captured='2018-08-01',
                location=scene.location))
        calibrated = {}
        for calibration in world.calibrations[s]:
            calibrated[calibration.channel] = token('calibrated_sensor', s, calibration.channel)
            tables['calibrated_sensor'].append(
                dict(
                    token=calibrated[calibration.channel],
                    sensor_token=token('sensor', calibration.channel),
                    translation=[float(v) for v in calibration.sensor_to_ego[:3, 3]],
                    rotation=matrix_quaternion(calibration.sensor_to_ego[:3, :3]),
                    camera_intrinsic=calibration.intrinsics.tolist() if calibration.is_camera else []))
        samples = [
            dict(
                token=token('sample', s, k),
                timestamp=world.timestamp(s, k),
                prev='',
                next='',
                scene_token=token('scene', s)) for k in range(scene.num_keyframes)
        ]
        _link(samples)
        tables['sample'] += samples
        tables['scene'].append(
            dict(
                token=token('scene', s),
                log_token=log_token,
                nbr_samples=len(samples),
                first_sample_token=samples[0]['token'],
                last_sample_token=samples[-1]['token'],
                name=world.scene_name(s),
                description=f'Synthetic drive on {scene.road}, {scene.location}.'))
        for channel in sensor_channels():
            chain = []
            for k in range(scene.num_keyframes):
                pose = world.ego_to_map(s, k)
                ego_token = token('ego_pose', s, k, channel)
                tables['ego_pose'].append(
                    dict(
                        token=ego_token,
                        timestamp=world.timestamp(s, k),
                        rotation=yaw_quaternion(float(scene.ego_yaw[k])),
                        translation=[float(pose[0, 3]), float(pose[1, 3]), 0.0]))
                is_camera = channel != LIDAR_CHANNEL
                chain.append(
                    dict(
                        token=token('sample_data', s, k, channel),
                        sample_token=samples[k]['token'],
                        ego_pose_token=ego_token,
                        calibrated_sensor_token=calibrated[channel],
                        timestamp=world.timestamp(s, k),
                        fileformat='jpg' if is_camera else 'pcd',
                        is_key_frame=True,
                        height=IMAGE_HEIGHT if is_camera else 0,
                        width=IMAGE_WIDTH if is_camera else 0,
                        filename=world.filename(s, k, channel),
                        prev='',
                        next=''))
            _link(chain)
            tables['sample_data'] += chain

        stats_by_object: Dict[int, Dict[int, Tuple[int, int]]] = {}
        for k in range(scene.num_keyframes):
            indices, box_points, box_rays = lidar_stats[(s, k)]
            for position, obj_index in enumerate(indices):
                stats_by_object.setdefault(obj_index, {})[k] = (int(box_points[position]), int(box_rays[position]))
        for obj_index, obj in enumerate(scene.objects):
            keyframes = np.nonzero(obj.present)[0]
            instance_token = token('instance', s, obj_index)
            annotations = []
            for k in keyframes:
                points, rays = stats_by_object[obj_index][int(k)]
                width, length, height = obj.size
                annotations.append(
                    dict(
                        token=token('sample_annotation', s, obj_index, int(k)),
                        sample_token=samples[k]['token'],
                        instance_token=instance_token,
                        visibility_token=_visibility_token(points, rays),
                        attribute_tokens=[attribute_token[obj.attribute]] if obj.attribute else [],
                        translation=[float(obj.xy[k, 0]), float(obj.xy[k, 1]), height / 2],
                        size=[width, length, height],
                        rotation=yaw_quaternion(float(obj.yaw[k])),
                        prev='',
                        next='',
                        num_lidar_pts=points,
                        num_radar_pts=0))
            _link(annotations)
            tables['sample_annotation'] += annotations
            tables['instance'].append(
                dict(
                    token=instance_token,
                    category_token=category_token[obj.category],
                    nbr_annotations=len(annotations),
                    first_annotation_token=annotations[0]['token'],
                    last_annotation_token=annotations[-1]['token']))
    return tables
