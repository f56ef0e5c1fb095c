"""Convert a nuScenes dataroot into per-camera BEV label PNGs and SemiBEVSeg info files.

Resumable: every PNG is written to a temporary file and renamed into place, so a PNG that exists is
complete and a restarted run skips it; info files are written (atomically) only after all labels.
A run killed at any point and started again ends with byte-identical output.
"""
import glob
import json
import multiprocessing
import os
import os.path as osp
import sys
import time
from typing import Dict, List, Optional, Tuple

import cv2
import numpy as np
from tqdm import tqdm

from ...fileio import write_bytes_atomic, write_json_atomic
from ...structures import BEV_CLASSES, BEVGrid
from ..info_files import LABEL_STAMP_NAME, label_stamp
from .bev_label_renderer import LABEL_PROTOCOLS, BEVLabelRenderer, CameraLabelInputs
from .map_layers import MapLayerGeometry, map_expansion_path
from .nuscenes_inputs import (box_bottom_footprints, box_label_channel, camera_channels, check_map_expansion,
                              check_nuscenes_dataroot, load_lidar_points, load_scene_split, sensor_to_map)
from .png_writer import encode_uint16_png

LABEL_DIR_NAME = 'bev_labels'
SPLITS = ('train', 'val', 'test')  # 'test' only where the scene split holds test scenes


def info_file_path(out_dir: str, split: str) -> str:
    """``<out_dir>/semibevseg_infos_<split>.json``."""
    return osp.join(out_dir, f'semibevseg_infos_{split}.json')


def sample_task(nusc, sample: dict, location: str, label_dir: str, skipped: Optional[List[str]] = None) -> dict:
    """Everything the workers need for one keyframe (plain arrays: no devkit object crosses processes).

    Args:
        skipped: When given, a camera whose pose records are missing is left out and described here
            instead of raising.

    Raises:
        ValueError: a missing LIDAR_TOP, or a pose token the tables do not hold (naming file and tokens).
    """
    lidar_record = nusc.get('sample_data', sample['data']['LIDAR_TOP']) if 'LIDAR_TOP' in sample['data'] else None
    if lidar_record is None:
        raise ValueError(f'sample {sample["token"]} has no LIDAR_TOP sample_data (needed for occlusion)')
    annotations = [nusc.get('sample_annotation', token) for token in sample['anns']]
    cameras = []
    for channel in camera_channels(nusc, sample):
        record = nusc.get('sample_data', sample['data'][channel])
        try:
            cam_to_map = sensor_to_map(nusc, record)
        except ValueError as error:
            if skipped is None:
                raise
            skipped.append(str(error))
            continue
        calibration = nusc.get('calibrated_sensor', record['calibrated_sensor_token'])
        cameras.append(
            dict(
                sample_data_token=record['token'],
                channel=channel,
                filename=record['filename'],
                width=int(record['width']),
                height=int(record['height']),
                cam_to_map=cam_to_map,
                cam2img=np.asarray(calibration['camera_intrinsic'], dtype=float),
                label_file=osp.join(label_dir, f'{record["token"]}.png')))
    return dict(
        sample_token=sample['token'],
        location=location,
        lidar_path=osp.join(nusc.dataroot, lidar_record['filename']),
        lidar_to_map=sensor_to_map(nusc, lidar_record),
        box_translation=np.array([a['translation'] for a in annotations], dtype=float).reshape(-1, 3),
        box_size=np.array([a['size'] for a in annotations], dtype=float).reshape(-1, 3),
        box_rotation=np.array([a['rotation'] for a in annotations], dtype=float).reshape(-1, 4),
        box_channels=np.array([box_label_channel(a['category_name']) for a in annotations], dtype=np.int64),
        cameras=cameras)


def camera_inputs_of_task(task: dict, lidar_points: np.ndarray) -> List[CameraLabelInputs]:
    """One :class:`CameraLabelInputs` per camera of a sample task (boxes and lidar-frame points shared)."""
    footprints = box_bottom_footprints(task['box_translation'], task['box_size'], task['box_rotation'])
    return [
        CameraLabelInputs(
            location=task['location'],
            cam_to_map=camera['cam_to_map'],
            cam2img=camera['cam2img'],
            image_width=camera['width'],
            box_footprints=footprints,
            box_channels=task['box_channels'],
            lidar_points=lidar_points,
            lidar_to_map=task['lidar_to_map']) for camera in task['cameras']
    ]


def scene_location(nusc, scene: dict) -> str:
    return nusc.get('log', scene['log_token'])['location']


def camera_label_inputs(nusc, sample_data_token: str) -> CameraLabelInputs:
    """The label inputs of one camera keyframe (pose, K, boxes, lidar), e.g. to re-render it yawed."""
    record = nusc.get('sample_data', sample_data_token)
    sample = nusc.get('sample', record['sample_token'])
    location = scene_location(nusc, nusc.get('scene', sample['scene_token']))
    task = sample_task(nusc, sample, location, label_dir='')
    inputs = camera_inputs_of_task(task, load_lidar_points(task['lidar_path']))
    channels = [camera['sample_data_token'] for camera in task['cameras']]
    if sample_data_token not in channels:
        raise ValueError(f'sample_data {sample_data_token} is not a camera keyframe')
    return inputs[channels.index(sample_data_token)]


def write_png_atomic(path: str, label: np.ndarray) -> None:
    """Write a uint16 PNG via a temporary file and ``os.replace``: the PNG at ``path`` is always complete.

    Raises:
        DiskFullError: The disk is full; names ``path`` and the bytes needed, and leaves no file at ``path``.
    """
    write_bytes_atomic(path, encode_uint16_png(label))


_WORKER_RENDERER: Optional[BEVLabelRenderer] = None


def _init_worker(renderer: BEVLabelRenderer) -> None:
    global _WORKER_RENDERER
    _WORKER_RENDERER = renderer
    cv2.setNumThreads(1)


def convert_sample_task(task: dict, renderer: Optional[BEVLabelRenderer] = None) -> Tuple[int, int]:
    """Render and write the labels of one keyframe's cameras that are not on disk yet.

    Returns:
        ``(written, already_present)`` camera counts.
    """
    renderer = renderer or _WORKER_RENDERER
    todo = [index for index, camera in enumerate(task['cameras']) if not osp.isfile(camera['label_file'])]
    if not todo:
        return 0, len(task['cameras'])
    inputs = camera_inputs_of_task(task, load_lidar_points(task['lidar_path']))
    labels = renderer.render_cameras(inputs[0], [inputs[i].cam_to_map for i in todo], [inputs[i].cam2img for i in todo],
                                     [inputs[i].image_width for i in todo])
    for index, label in zip(todo, labels):
        write_png_atomic(task['cameras'][index]['label_file'], label)
    return len(todo), len(task['cameras']) - len(todo)


def _build_plan(nusc,
                split_scenes: Dict[str, List[str]],
                root_path: str,
                label_dir: str,
                skipped: Optional[List[str]] = None) -> Tuple[List[dict], Dict[str, List[dict]], Dict[str, int]]:
    """Tasks for every keyframe of the split's scenes, the info items per split, scenes per split.

    Every input file and record is checked here, before anything is written. With ``skipped`` given, a
    camera whose image or pose is missing, or a keyframe whose lidar sweep or pose is, is left out (no
    label, no info item; keyframe indices stay those of the scene) and described in ``skipped``.
    """
    scene_split = {name: split for split in split_scenes for name in split_scenes[split]}
    tasks, items, num_scenes = [], {split: [] for split in split_scenes}, {split: 0 for split in split_scenes}
    for scene in nusc.scene:
        split = scene_split.get(scene['name'])
        if split is None:
            continue
        num_scenes[split] += 1
        location = scene_location(nusc, scene)
        token, keyframe_index = scene['first_sample_token'], 0
        while token:
            sample = nusc.get('sample', token)
            try:
                task = sample_task(nusc, sample, location, label_dir, skipped)
                if not osp.isfile(task['lidar_path']):
                    raise FileNotFoundError(f'lidar file not found: {task["lidar_path"]} (sample '
                                            f'{sample["token"]})')
            except (FileNotFoundError, ValueError) as error:
                if skipped is None:
                    raise
                skipped.append(f'keyframe {sample["token"]} of scene {scene["name"]}: {error}')
                token, keyframe_index = sample['next'], keyframe_index + 1
                continue
            kept = []
            for camera in task['cameras']:
                img_file = osp.join(root_path, camera['filename'])
                if not osp.isfile(img_file):
                    message = f'image file not found: {img_file} (sample_data {camera["sample_data_token"]})'
                    if skipped is None:
                        raise FileNotFoundError(message)
                    skipped.append(message)
                    continue
                kept.append(camera)
                items[split].append(
                    dict(
                        sample_data_token=camera['sample_data_token'],
                        sample_token=sample['token'],
                        scene_name=scene['name'],
                        keyframe_index=keyframe_index,
                        camera=camera['channel'],
                        img_path=camera['filename'],
                        img_width=camera['width'],
                        img_height=camera['height'],
                        cam2img=camera['cam2img'].tolist(),
                        label_path=osp.relpath(camera['label_file'], root_path)))
            task['cameras'] = kept
            if kept:
                tasks.append(task)
            token, keyframe_index = sample['next'], keyframe_index + 1
    return tasks, items, num_scenes


def _prepare_label_dir(label_dir: str, stamp: dict) -> None:
    """Create the label folder, refuse one holding labels of another protocol, drop stale temp files."""
    os.makedirs(label_dir, exist_ok=True)
    stamp_path = osp.join(label_dir, LABEL_STAMP_NAME)
    if osp.isfile(stamp_path):
        with open(stamp_path) as stream:
            existing = json.load(stream)
        if existing != stamp:
            raise ValueError(f'{label_dir} already holds labels made with {existing}, not {stamp}; use another '
                             f'--out-dir or delete that folder')
    else:
        write_json_atomic(stamp_path, stamp)
    for stale in glob.glob(osp.join(label_dir, '*.tmp*')):
        os.remove(stale)


def convert_nuscenes(root_path: str,
                     version: str,
                     out_dir: str,
                     workers: int = 1,
                     protocol: str = 'exact',
                     grid: BEVGrid = BEVGrid(),
                     progress: bool = True,
                     skip_damaged: bool = False) -> dict:
    """Write ``<out_dir>/bev_labels/<token>.png`` for every camera keyframe and the info files.

    One info file per split of the scene split: train and val, plus test when the split has test scenes.

    Args:
        root_path: nuScenes dataroot (tables under ``<root_path>/<version>``).
        version: e.g. ``v1.0-trainval``, ``v1.0-mini``.
        out_dir: Output folder (usually the dataroot itself).
        workers: Worker processes (1: in this process).
        protocol: ``'exact'`` or ``'pon-convex'``.
        grid: The BEV grid.
        progress: Show a tqdm bar.
        skip_damaged: Leave out (and count) camera samples whose image or pose record is missing and
            keyframes whose lidar sweep or pose is, instead of failing; each is named on stderr.

    Every input is checked before the first file is written, so a damaged dataroot fails (naming the file
    and token) with nothing written; a later run on the repaired dataroot gives a clean run's bytes.

    Returns:
        Summary with per-split image / keyframe / scene counts, labels written and already present, and
        ``skipped`` (count) with ``skipped_samples`` (what and why), and ``seconds`` (``setup``: tables, maps
        and checks; ``labels``: rendering and writing; ``labels_cpu``: this process's CPU time for it, i.e.
        without the workers'; ``total``).
    """
    from nuscenes import NuScenes
    start = time.perf_counter()
    if protocol not in LABEL_PROTOCOLS:
        raise ValueError(f'unknown label protocol {protocol!r}, expected one of {LABEL_PROTOCOLS}')
    check_nuscenes_dataroot(root_path, version)
    split_scenes, split_path = load_scene_split(root_path)
    try:
        nusc = NuScenes(version=version, dataroot=root_path, verbose=False)
    except json.JSONDecodeError as error:
        raise ValueError(f'a nuScenes table in {osp.join(root_path, version)} is not valid JSON: {error}') from error
    label_dir = osp.join(out_dir, LABEL_DIR_NAME)
    damaged: Optional[List[str]] = [] if skip_damaged else None
    tasks, items, num_scenes = _build_plan(nusc, split_scenes, root_path, label_dir, damaged)
    for message in damaged or ():
        print(f'skipped: {message}', file=sys.stderr)
    locations = sorted({task['location'] for task in tasks})
    for location in locations:
        check_map_expansion(map_expansion_path(root_path, location))
    renderer = BEVLabelRenderer(
        {location: MapLayerGeometry.from_dataroot(root_path, location, protocol)
         for location in locations}, grid, protocol)
    _prepare_label_dir(label_dir, label_stamp(protocol, grid.to_dict(), BEV_CLASSES))
    for stale in glob.glob(osp.join(out_dir, 'semibevseg_infos_*.json.*.tmp')):
        os.remove(stale)

    written = present = 0
    total = sum(len(task['cameras']) for task in tasks)
    labels_start, labels_cpu_start = time.perf_counter(), time.process_time()
    with tqdm(total=total, unit='camera', desc='BEV labels', disable=not progress, file=sys.stderr) as bar:
        if workers <= 1:
            results = (convert_sample_task(task, renderer) for task in tasks)
            for done, skipped in results:
                written, present = written + done, present + skipped
                bar.update(done + skipped)
        else:
            method = 'fork' if 'fork' in multiprocessing.get_all_start_methods() else 'spawn'
            chunksize = max(1, min(16, len(tasks) // (workers * 8)))
            with multiprocessing.get_context(method).Pool(workers, _init_worker, (renderer, )) as pool:
                for done, skipped in pool.imap_unordered(convert_sample_task, tasks, chunksize):
                    written, present = written + done, present + skipped
                    bar.update(done + skipped)

    labels_seconds, labels_cpu_seconds = time.perf_counter() - labels_start, time.process_time() - labels_cpu_start
    metainfo = dict(
        dataset='nuscenes',
        version=version,
        classes=list(BEV_CLASSES),
        bev_grid=grid.to_dict(),
        label_protocol=protocol,
        scene_split=osp.basename(split_path))
    summary = dict(
        version=version,
        label_protocol=protocol,
        written=written,
        already_present=present,
        splits={},
        skipped=len(damaged or ()),
        skipped_samples=list(damaged or ()),
        seconds=dict(setup=labels_start - start, labels=labels_seconds, labels_cpu=labels_cpu_seconds))
    for split in (name for name in SPLITS if name in split_scenes):
        path = info_file_path(out_dir, split)
        write_json_atomic(path, dict(metainfo=dict(metainfo, split=split), data_list=items[split]))
        summary['splits'][split] = dict(
            images=len(items[split]),
            keyframes=len({item['sample_token']
                           for item in items[split]}),
            scenes=num_scenes[split],
            info_file=path)
    summary['seconds']['total'] = time.perf_counter() - start
    return summary
