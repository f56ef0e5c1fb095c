"""Read what a label depends on from a nuScenes dataroot: checked tables, poses, boxes, lidar, splits."""
import json
import os
import os.path as osp
from typing import Dict, List, Tuple

import numpy as np

from ...structures import BEV_CLASSES, INVALID_BIT

NUSCENES_TABLES = ('attribute', 'calibrated_sensor', 'category', 'ego_pose', 'instance', 'log', 'map', 'sample',
                   'sample_annotation', 'sample_data', 'scene', 'sensor', 'visibility')
# PON's camera order; any further camera channel follows alphabetically.
CAMERA_ORDER = ('CAM_FRONT', 'CAM_FRONT_LEFT', 'CAM_FRONT_RIGHT', 'CAM_BACK_LEFT', 'CAM_BACK_RIGHT', 'CAM_BACK')
PON_SPLIT_FILE = osp.join(osp.dirname(osp.dirname(osp.abspath(__file__))), 'splits', 'pon_nuscenes_split.json')
DATAROOT_SPLIT_NAME = 'semibevseg_split.json'
LIDAR_POINT_BYTES = 5 * 4  # x, y, z, intensity, ring index as float32


def check_nuscenes_dataroot(dataroot: str, version: str) -> None:
    """Fail early, naming the path, on anything the devkit would trip over less clearly.

    Raises:
        FileNotFoundError: dataroot, version folder, a table, or a map PNG named by the map table.
    """
    if not osp.isdir(dataroot):
        raise FileNotFoundError(f'nuScenes dataroot not found: {dataroot}')
    table_root = osp.join(dataroot, version)
    if not osp.isdir(table_root):
        found = sorted(name for name in os.listdir(dataroot) if osp.isfile(osp.join(dataroot, name, 'scene.json')))
        raise FileNotFoundError(f'unknown nuScenes version {version!r}: {table_root} does not exist '
                                f'(versions found in {dataroot}: {found})')
    for table in NUSCENES_TABLES:
        path = osp.join(table_root, f'{table}.json')
        if not osp.isfile(path):
            raise FileNotFoundError(f'nuScenes table missing: {path}')
        check_table_complete(path)
    try:
        with open(osp.join(table_root, 'map.json')) as stream:
            map_records = json.load(stream)
    except json.JSONDecodeError as error:
        raise ValueError(f'nuScenes table {osp.join(table_root, "map.json")} is not valid JSON: {error}') from error
    for record in map_records:
        path = osp.join(dataroot, record['filename'])
        if not osp.isfile(path):
            raise FileNotFoundError(f'map mask missing: {path} (named by {table_root}/map.json)')


def _edge_byte(stream, from_end: bool) -> bytes:
    """The first (or last) non-whitespace byte of a file, reading at most a few KiB."""
    size = stream.seek(0, os.SEEK_END)
    start = max(0, size - 4096) if from_end else 0
    stream.seek(start)
    chunk = stream.read(4096).strip()
    return chunk[-1:] if from_end else chunk[:1]


def check_table_complete(path: str) -> None:
    """Refuse a table JSON that is cut short, without parsing it (a JSON list starts with ``[``, ends with ``]``).

    Raises:
        ValueError: naming the file, when it is empty or does not end like a complete JSON list.
    """
    with open(path, 'rb') as stream:
        first, last = _edge_byte(stream, False), _edge_byte(stream, True)
    if first != b'[' or last != b']':
        raise ValueError(f'nuScenes table {path} is cut short or not a JSON list (starts with {first!r}, ends with '
                         f'{last!r}); copy it again from the nuScenes download')


def check_map_expansion(path: str) -> None:
    """Refuse a map expansion ``NuScenesMap`` cannot read, naming the file (the devkit's message does not).

    Raises:
        FileNotFoundError: the file is missing.
        ValueError: it is not valid JSON, or its ``version`` is below 1.3 (compared as the devkit does).
    """
    if not osp.isfile(path):
        raise FileNotFoundError(f'map expansion file not found: {path}')
    try:
        with open(path) as stream:
            version = json.load(stream).get('version', '1.0')
    except (json.JSONDecodeError, AttributeError) as error:
        raise ValueError(f'map expansion file {path} could not be loaded: not a valid JSON object ({error})') \
            from error
    if str(version) < '1.3':
        raise ValueError(f'map expansion file {path} could not be loaded: its version is {version!r}, NuScenesMap '
                         f'needs 1.3 or newer (nuScenes-map-expansion-v1.3)')


def load_scene_split(dataroot: str) -> Tuple[Dict[str, List[str]], str]:
    """The scene split to convert: ``<dataroot>/semibevseg_split.json`` if present, else PON's.

    Returns:
        ``({'train': [...], 'val': [...]}, path of the split file)``, plus ``'test': [...]`` when the file
        has a non-empty ``test`` list (held-out scenes, e.g. a synthetic world made with ``--test-scenes``).

    Raises:
        ValueError: ``train`` / ``val`` (or a present ``test``) is not a list, or a scene is in two splits;
            the message names the file, the split and the scene.
    """
    path = osp.join(dataroot, DATAROOT_SPLIT_NAME)
    if not osp.isfile(path):
        path = PON_SPLIT_FILE
    with open(path) as stream:
        split = json.load(stream)
    for name in ('train', 'val'):
        if not isinstance(split.get(name), list):
            raise ValueError(f'scene split {path} needs a list of scene names under {name!r}')
    if 'test' in split and not isinstance(split['test'], list):
        raise ValueError(f'scene split {path}: {"test"!r} must be a list of scene names, got {split["test"]!r}')
    scenes = {'train': list(split['train']), 'val': list(split['val'])}
    if split.get('test'):
        scenes['test'] = list(split['test'])
    seen: Dict[str, str] = {}
    for name, names in scenes.items():
        for scene in names:
            if scene in seen:
                raise ValueError(f'scene split {path}: scene {scene!r} is in both {seen[scene]!r} and {name!r}')
            seen[scene] = name
    return scenes, path


def quaternions_to_matrices(quaternions: np.ndarray) -> np.ndarray:
    """``B x 4`` quaternions ``(w, x, y, z)`` (normalised here) -> ``B x 3 x 3`` rotation matrices."""
    q = np.asarray(quaternions, dtype=np.float64).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y), 2 * (x * y + w * z), 1 - 2 *
        (x * x + z * z), 2 * (y * z - w * x), 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    ],
                    axis=1).reshape(-1, 3, 3)


def box_bottom_footprints(translation: np.ndarray, size: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Map-frame ``(x, y)`` of the bottom corners of boxes, as the devkit's ``Box.bottom_corners()``.

    Vectorised over boxes (the devkit builds one ``Box`` object per annotation and camera).

    Args:
        translation: ``B x 3`` box centres.
        size: ``B x 3`` ``(width, length, height)``.
        rotation: ``B x 4`` quaternions ``(w, x, y, z)``.

    Returns:
        ``B x 4 x 2``.
    """
    size = np.asarray(size, dtype=np.float64).reshape(-1, 3)
    width, length, height = size[:, 0:1], size[:, 1:2], size[:, 2:3]
    # Box.corners() columns 2, 3, 7, 6: the bottom face, in ring order.
    local = np.stack([
        length / 2 * np.array([1, 1, -1, -1]), width / 2 * np.array([-1, 1, 1, -1]),
        np.repeat(-height / 2, 4, axis=1)
    ],
                     axis=1)  # B x 3 x 4
    corners = quaternions_to_matrices(rotation) @ local + np.asarray(translation, dtype=np.float64).reshape(-1, 3, 1)
    return corners[:, :2, :].transpose(0, 2, 1)


def box_label_channel(category_name: str) -> int:
    """Label channel of an annotation: its detection class (devkit mapping) or the invalid bit."""
    from nuscenes.eval.detection.utils import category_to_detection_name
    detection_name = category_to_detection_name(category_name)
    return BEV_CLASSES.index(detection_name) if detection_name in BEV_CLASSES else INVALID_BIT


def load_lidar_points(path: str) -> np.ndarray:
    """``N x 3`` float32 points of a ``.pcd.bin`` sweep in the lidar frame, via the devkit's ``LidarPointCloud``.

    Raises:
        FileNotFoundError / ValueError naming ``path`` for a missing or truncated file.
    """
    from nuscenes.utils.data_classes import LidarPointCloud
    if not osp.isfile(path):
        raise FileNotFoundError(f'lidar file not found: {path}')
    size = osp.getsize(path)
    if size % LIDAR_POINT_BYTES:
        raise ValueError(f'lidar file {path} has {size} bytes, not a whole number of {LIDAR_POINT_BYTES}-byte '
                         f'points (truncated?)')
    return np.ascontiguousarray(LidarPointCloud.from_file(path).points[:3].T)


def pose_matrix(record: dict) -> np.ndarray:
    """4 x 4 transform of an ``ego_pose`` or ``calibrated_sensor`` record (devkit ``transform_matrix``)."""
    from nuscenes.utils.geometry_utils import transform_matrix
    from pyquaternion import Quaternion
    return transform_matrix(record['translation'], Quaternion(record['rotation']))


def _record(nusc, table: str, token: str, sample_data: dict) -> dict:
    try:
        return nusc.get(table, token)
    except KeyError:
        raise ValueError(f'sample_data {sample_data["token"]} ({sample_data.get("filename", "?")}) names '
                         f'{table} {token}, which {osp.join(nusc.table_root, table + ".json")} does not '
                         f'hold') from None


def sensor_to_map(nusc, sample_data: dict) -> np.ndarray:
    """``ego_pose @ calibrated_sensor`` of a sample_data record: sensor frame -> map frame.

    Raises:
        ValueError: a pose token the tables do not hold, naming the table file and both tokens.
    """
    pose = pose_matrix(_record(nusc, 'ego_pose', sample_data['ego_pose_token'], sample_data))
    return pose @ pose_matrix(_record(nusc, 'calibrated_sensor', sample_data['calibrated_sensor_token'], sample_data))


def camera_channels(nusc, sample: dict) -> List[str]:
    """The sample's camera channels, PON's order first."""
    cameras = [
        channel for channel, token in sample['data'].items()
        if nusc.get('sample_data', token)['sensor_modality'] == 'camera'
    ]
    known = [channel for channel in CAMERA_ORDER if channel in cameras]
    return known + sorted(set(cameras) - set(known))
