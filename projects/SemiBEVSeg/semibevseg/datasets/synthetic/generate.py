"""Entry point: write a synthetic nuScenes-format dataroot.

Order of writing: sensor files (by parallel workers, one keyframe per task), then maps, then the tables
and the split. Every file is written atomically and the tables only after everything they point to, so
an interrupted run never leaves a dataroot the devkit would load with missing or half-written files.
Temporaries a killed run left behind are removed when the next run starts. Outputs depend only on the
arguments (not on ``workers``): files are byte-identical across runs.
"""
import json
import multiprocessing
import os
import shutil
import sys
from typing import Dict, List, Optional, Tuple

import cv2
import numpy as np
from tqdm import tqdm

from ...fileio import write_bytes_atomic
from .lidar import cast_sweep
from .renderer import CameraRays, encode_jpeg, render_camera
from .sensors import IMAGE_HEIGHT, IMAGE_WIDTH
from .tables import LidarStats, build_tables, map_filename
from .world import SyntheticWorld, WorldConfig
from .writer import atomic_write_json, atomic_write_png, map_expansion_json, remove_temporaries, write_tables

DEFAULT_SCENES = 8
DEFAULT_SAMPLES_PER_SCENE = 20
DEFAULT_RENDER_SCALE = 0.5
SPLIT_FILENAME = 'semibevseg_split.json'
TRAIN_FRACTION = 0.75

# Per-process state: the world (built by the worker initializer), where to write, and the camera rays of
# the log being rendered.
_WORLD: Optional[SyntheticWorld] = None
_OUT_DIR = ''
_RENDER_SCALE = DEFAULT_RENDER_SCALE
_RAYS: Dict[Tuple[bytes, float], CameraRays] = {}


def _init_worker(config: WorldConfig, out_dir: str, render_scale: float, pooled: bool = False) -> None:
    global _WORLD, _OUT_DIR, _RENDER_SCALE
    if pooled:
        cv2.setNumThreads(1)  # parallelism comes from the worker processes; avoid oversubscribing cores
    if _WORLD is None or _WORLD.config != config:
        _WORLD = SyntheticWorld(config)
    _OUT_DIR, _RENDER_SCALE = out_dir, render_scale


def _camera_rays(intrinsics: np.ndarray) -> CameraRays:
    key = (np.asarray(intrinsics, dtype=np.float64).tobytes(), _RENDER_SCALE)
    if key not in _RAYS:
        if len(_RAYS) >= 6:  # keep one log's rig (six cameras) in memory
            _RAYS.clear()
        _RAYS[key] = CameraRays(intrinsics, IMAGE_WIDTH, IMAGE_HEIGHT, _RENDER_SCALE)
    return _RAYS[key]


def _render_keyframe(task: Tuple[int, int]) -> Tuple[Tuple[int, int], List[int], np.ndarray, np.ndarray]:
    """Render and write the six images and the lidar sweep of one keyframe; return its lidar statistics."""
    scene_index, keyframe = task
    world = _WORLD
    location = world.locations[scene_index]
    ground = world.grounds[location]
    indices, boxes, colours = world.boxes_at(scene_index, keyframe)
    ego_to_map = world.ego_to_map(scene_index, keyframe)
    sweep = None
    for calibration in world.calibrations[scene_index]:
        sensor_to_map = ego_to_map @ calibration.sensor_to_ego
        path = os.path.join(_OUT_DIR, world.filename(scene_index, keyframe, calibration.channel))
        if calibration.is_camera:
            rays = _camera_rays(calibration.intrinsics)
            write_bytes_atomic(path, encode_jpeg(render_camera(rays, sensor_to_map, ground, boxes, colours)))
        else:
            sweep = cast_sweep(sensor_to_map, ground, boxes)
            write_bytes_atomic(path, sweep.points.tobytes())
    return (scene_index, keyframe), indices, sweep.box_points, sweep.box_rays


def _worker_context() -> multiprocessing.context.BaseContext:
    """How to start workers: fork only from a single-threaded process, else a fork server (or spawn).

    A child forked from a process with other threads (OpenCV's or torch's pools, e.g. after an in-process
    run) can inherit a lock one of them held and hang. A fork server is a fresh process that imports this
    module once (a few seconds) and then forks workers that build the world themselves.
    """
    methods = multiprocessing.get_all_start_methods()
    if 'fork' in methods and _thread_count() == 1:
        return multiprocessing.get_context('fork')  # workers inherit the world already built
    if 'forkserver' in methods:
        context = multiprocessing.get_context('forkserver')
        context.set_forkserver_preload([__name__])
        return context
    return multiprocessing.get_context('spawn')


def _thread_count() -> int:
    """Operating-system threads of this process (0 where /proc is not available: treated as unknown)."""
    try:
        return len(os.listdir('/proc/self/task'))
    except OSError:
        return 0


def scene_split(scene_names: List[str], val_scenes: Optional[int] = None, test_scenes: int = 0) -> Dict[str, List[str]]:
    """Split scenes in order: training first, then validation, then (optionally) test scenes.

    Args:
        scene_names: All scene names, in scene order.
        val_scenes: Number of validation scenes; ``None``: the last ``1 - TRAIN_FRACTION`` of the scenes not
            held out for test (at least one if possible), the split of the default world.
        test_scenes: Number of held-out test scenes (the last ones); 0: no ``test`` entry at all, so a
            world generated without test scenes has the same split file as before test scenes existed.

    Returns:
        ``{'train': [...], 'val': [...]}`` plus ``'test': [...]`` when ``test_scenes > 0``.

    Raises:
        ValueError: a negative count, or counts that leave no training scene (the message gives them).
    """
    if test_scenes < 0 or (val_scenes is not None and val_scenes < 0):
        raise ValueError(f'val_scenes and test_scenes must not be negative, got {val_scenes} and {test_scenes}')
    if test_scenes >= len(scene_names):
        raise ValueError(f'{len(scene_names)} scenes leave no training scene with test_scenes={test_scenes}')
    pool = scene_names[:len(scene_names) - test_scenes] if test_scenes else list(scene_names)
    if val_scenes is None:
        num_train = int(round(TRAIN_FRACTION * len(pool)))
        if len(pool) > 1:
            num_train = min(max(num_train, 1), len(pool) - 1)
    else:
        num_train = len(pool) - val_scenes
    if num_train < 1:
        raise ValueError(f'{len(scene_names)} scenes leave no training scene with val_scenes={val_scenes} and '
                         f'test_scenes={test_scenes}')
    split = dict(train=pool[:num_train], val=pool[num_train:])
    if test_scenes:
        split['test'] = scene_names[len(scene_names) - test_scenes:]
    return split


def generate_synthetic_world(out_dir: str,
                             num_scenes: int = DEFAULT_SCENES,
                             samples_per_scene: int = DEFAULT_SAMPLES_PER_SCENE,
                             seed: int = 0,
                             workers: int = 1,
                             version: str = 'v1.0-mini',
                             render_scale: float = DEFAULT_RENDER_SCALE,
                             val_scenes: Optional[int] = None,
                             test_scenes: int = 0,
                             progress: bool = False) -> dict:
    """Write a synthetic nuScenes-format dataroot that the unmodified nuscenes-devkit loads.

    Args:
        out_dir: Dataroot to write (created if missing).
        num_scenes: Number of scenes (one log each; locations cycle through the four nuScenes maps).
        samples_per_scene: Keyframes per scene (2 Hz).
        seed: World seed; outputs are byte-identical for identical arguments.
        workers: Worker processes rendering keyframes in parallel.
        version: Table directory name (``NuScenes(version=...)``).
        render_scale: Fraction of 1600 x 900 at which images are rendered before upsampling.
        val_scenes: Validation scenes of the split (``None``: a quarter of the non-test scenes).
        test_scenes: Held-out test scenes, the last ones (0: the split has no ``test`` entry).
        progress: Show a tqdm bar of rendered keyframes on stderr.

    Returns:
        Summary dict: dataroot, version, seed, locations, counts per table, split sizes and split file.
    """
    global _WORLD
    if workers < 1:
        raise ValueError(f'workers must be at least 1, got {workers}')
    if not 0.1 <= render_scale <= 1.0:
        raise ValueError(f'render_scale must be in [0.1, 1], got {render_scale}')
    if not version or os.sep in version:
        raise ValueError(f'version must be a plain directory name such as v1.0-mini, got {version!r}')
    config = WorldConfig(num_scenes=num_scenes, samples_per_scene=samples_per_scene, seed=seed)
    # Refuse impossible split counts before rendering anything.
    scene_split([f'{index}' for index in range(num_scenes)], val_scenes, test_scenes)
    world = _WORLD = SyntheticWorld(config)  # forked workers inherit it
    os.makedirs(out_dir, exist_ok=True)
    remove_temporaries(out_dir)
    # Old tables would point at files this run rewrites: drop them, so until this run's tables are
    # written the dataroot is refused by the devkit instead of loading mismatched data.
    table_root = os.path.join(out_dir, version)
    if os.path.isdir(table_root):
        shutil.rmtree(table_root)
    tasks = [(s, k) for s in range(num_scenes) for k in range(samples_per_scene)]
    lidar_stats: LidarStats = {}
    with tqdm(total=len(tasks), unit='keyframe', desc='synthetic world', disable=not progress, file=sys.stderr) as bar:
        if workers == 1:
            _init_worker(config, out_dir, render_scale)
            # Single-threaded OpenCV here too: its thread pool would make later forks from this process unsafe.
            previous_threads = cv2.getNumThreads()
            cv2.setNumThreads(1)
            try:
                for key, indices, points, rays in map(_render_keyframe, tasks):
                    lidar_stats[key] = (indices, points, rays)
                    bar.update()
            finally:
                cv2.setNumThreads(previous_threads)
        else:
            context = _worker_context()
            with context.Pool(
                    workers, initializer=_init_worker, initargs=(config, out_dir, render_scale, True)) as pool:
                # Keyframes of a scene go to one worker together, so it builds that log's camera rays once.
                for key, indices, points, rays in pool.imap_unordered(
                        _render_keyframe, tasks, chunksize=max(1, samples_per_scene // 2)):
                    lidar_stats[key] = (indices, points, rays)
                    bar.update()

    for location, layout in world.layouts.items():
        atomic_write_png(os.path.join(out_dir, map_filename(location)), world.grounds[location].semantic_prior())
        atomic_write_json(
            os.path.join(out_dir, 'maps', 'expansion', f'{location}.json'), map_expansion_json(layout, seed))
    tables = build_tables(world, lidar_stats)
    write_tables(table_root, tables)
    split = scene_split([world.scene_name(s) for s in range(num_scenes)], val_scenes, test_scenes)
    split_path = os.path.join(out_dir, SPLIT_FILENAME)
    write_bytes_atomic(split_path, json.dumps(split, indent=2).encode())
    return dict(
        dataroot=os.path.abspath(out_dir),
        version=version,
        seed=seed,
        locations=list(world.layouts),
        counts={
            name: len(records)
            for name, records in tables.items()
        },
        split={
            name: len(names)
            for name, names in split.items()
        },
        split_file=split_path)
