"""Label conversion speed: keyframe-cameras per second with one worker and with all workers.

Converts a nuScenes-format dataroot (the synthetic world by default) with ``convert_nuscenes`` into
fresh temporary folders and times the label loop (rendering + PNG writing; table, map loading and input
checks are reported separately as ``setup_s``). Each configuration runs ``--repeats`` times, interleaved,
and the best run counts (the machine may be shared).

``--densify M`` first writes a linked copy of the dataroot whose map polygons have a vertex at least every
``M`` metres along their edges (same shapes; real nuScenes maps are sampled far more finely than the
synthetic world's), to show how both converters scale with map detail.

With ``--pon-repo`` it also times PON's single-process ``scripts/make_nuscenes_labels.py`` (a local copy
of tom-roddick/mono-semantic-maps with its rot patched: ``np.bool``, Shapely 2 ``STRtree.query``
indices and multi-part iteration, ``collections.Iterable``, Pillow mode-'I' PNGs; ``yacs`` importable)
on the same data, and checks that ``--pon-convex-fill`` reproduces its labels bit for bit.

Prints one JSON document (and writes it with ``--out``).

Examples:
    python benchmarks/label_conversion.py --data-root data/synthetic-nuscenes
    python benchmarks/label_conversion.py --data-root data/synthetic-nuscenes --pon-repo /tmp/mono-semantic-maps
"""
import argparse
import glob
import json
import os
import os.path as osp
import platform
import shutil
import subprocess
import sys
import tempfile
from typing import List

import numpy as np

from projects.SemiBEVSeg.semibevseg.fileio import print_json_report

# Runs PON's label loop on a dataroot and prints {"cameras": N, "labels_s": T, "setup_s": S} (argv: repo,
# dataroot, version, output folder; PYTHONPATH holds the repo). Timing covers process_scene over every scene, as
# in its __main__.
PON_DRIVER = r'''
import json, os, sys, time
repo, root, version, out = sys.argv[1:5]
import scripts.make_nuscenes_labels as pon
import src.data.nuscenes.utils as nusc_utils
from nuscenes import NuScenes
from src.utils.configs import get_default_configuration
config = get_default_configuration()
config.merge_from_file(os.path.join(repo, 'configs/datasets/nuscenes.yml'))
config.merge_from_list(['dataroot', root, 'nuscenes_version', version, 'label_root', out])
start = time.perf_counter()
nuscenes = NuScenes(version, root, verbose=False)
locations = sorted({nuscenes.get('log', scene['log_token'])['location'] for scene in nuscenes.scene})
map_data = {location: pon.load_map_data(root, location) for location in locations}
os.makedirs(out, exist_ok=True)
labels_start, cpu_start = time.perf_counter(), time.process_time()
cameras = 0
for scene in nuscenes.scene:
    pon.process_scene(nuscenes, map_data, scene, config)
    cameras += 6 * sum(1 for _ in nusc_utils.iterate_samples(nuscenes, scene['first_sample_token']))
print(json.dumps(dict(cameras=cameras, labels_s=time.perf_counter() - labels_start,
                      labels_cpu_s=time.process_time() - cpu_start, setup_s=labels_start - start)))
'''


def parse_args(argv: List[str] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--data-root', default='data/synthetic-nuscenes', help='nuScenes-format dataroot')
    parser.add_argument('--version', default='v1.0-mini')
    parser.add_argument('--workers', type=int, default=os.cpu_count(), help='"all workers" (default: CPU count)')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--pon-repo', help="PON's repository (patched copy) to time side by side")
    parser.add_argument('--densify', type=float, help='subdivide map polygon edges to at most this many metres')
    parser.add_argument('--out', help='also write the JSON here')
    return parser.parse_args(argv)


def densified_dataroot(data_root: str, spacing: float) -> str:
    """A temporary dataroot linking to ``data_root`` with every map polygon edge subdivided to <= ``spacing`` m."""
    root = tempfile.mkdtemp(prefix='densified-dataroot-')
    for name in os.listdir(data_root):
        if name != 'maps':
            os.symlink(osp.abspath(osp.join(data_root, name)), osp.join(root, name))
    shutil.copytree(osp.join(data_root, 'maps'), osp.join(root, 'maps'))
    for path in glob.glob(osp.join(root, 'maps', 'expansion', '*.json')):
        with open(path) as stream:
            expansion = json.load(stream)
        nodes = {node['token']: (node['x'], node['y']) for node in expansion['node']}

        def densify(tokens: List[str]) -> List[str]:
            result = []
            for first, second in zip(tokens, tokens[1:] + tokens[:1]):
                result.append(first)
                start, end = np.array(nodes[first]), np.array(nodes[second])
                steps = int(np.ceil(np.linalg.norm(end - start) / spacing))
                for step in range(1, steps):
                    token = f'{first}-{second}-{step}'
                    x, y = start + (end - start) * step / steps
                    nodes[token] = (float(x), float(y))
                    expansion['node'].append(dict(token=token, x=float(x), y=float(y)))
                    result.append(token)
            return result

        for polygon in expansion['polygon']:
            polygon['exterior_node_tokens'] = densify(polygon['exterior_node_tokens'])
            for hole in polygon['holes']:
                hole['node_tokens'] = densify(hole['node_tokens'])
        with open(path, 'w') as stream:
            json.dump(expansion, stream)
    return root


def time_ours(data_root: str, version: str, workers: int, protocol: str = 'exact') -> dict:
    from projects.SemiBEVSeg.semibevseg.datasets.converters import convert_nuscenes
    out_dir = tempfile.mkdtemp(prefix='label-benchmark-')
    try:
        summary = convert_nuscenes(data_root, version, out_dir, workers=workers, protocol=protocol, progress=False)
        cameras = summary['written']
        return dict(
            cameras=cameras,
            labels_s=summary['seconds']['labels'],
            setup_s=summary['seconds']['setup'],
            labels_cpu_s=summary['seconds']['labels_cpu'] if workers == 1 else None,
            out_dir=out_dir)
    except BaseException:
        shutil.rmtree(out_dir, ignore_errors=True)
        raise


def time_pon(pon_repo: str, data_root: str, version: str) -> dict:
    out_dir = tempfile.mkdtemp(prefix='pon-labels-')
    repo = osp.abspath(pon_repo)
    python_path = os.pathsep.join(filter(None, (repo, os.environ.get('PYTHONPATH'))))
    result = subprocess.run([sys.executable, '-c', PON_DRIVER, repo,
                             osp.abspath(data_root), version, out_dir],
                            capture_output=True,
                            text=True,
                            env=dict(os.environ, OMP_NUM_THREADS='1', PYTHONPATH=python_path))
    if result.returncode != 0:
        shutil.rmtree(out_dir, ignore_errors=True)
        raise RuntimeError(f"PON's script failed:\n{result.stderr[-3000:]}")
    return dict(json.loads(result.stdout.strip().splitlines()[-1]), out_dir=out_dir)


def mismatched_cells(ours_dir: str, pon_dir: str) -> dict:
    """Cells differing between our pon-convex labels and PON's, over the labels both wrote."""
    import cv2
    cells = files = compared = 0
    for path in sorted(glob.glob(osp.join(ours_dir, 'bev_labels', '*.png'))):
        pon_path = osp.join(pon_dir, osp.basename(path))
        if not osp.exists(pon_path):
            continue
        difference = cv2.imread(path, cv2.IMREAD_UNCHANGED) != cv2.imread(pon_path, cv2.IMREAD_UNCHANGED)
        cells += int(difference.sum())
        files += int(difference.any())
        compared += 1
    return dict(labels_compared=compared, labels_differing=files, cells_differing=cells)


def best(runs: List[dict]) -> dict:
    """The fastest run's figures; single-process runs also give cameras per CPU second (robust to a
    shared machine, where wall time also counts other processes' turns)."""
    run = min(runs, key=lambda r: r['labels_s'])
    result = dict(
        keyframe_cameras=run['cameras'],
        keyframe_cameras_per_s=run['cameras'] / run['labels_s'],
        labels_s=run['labels_s'],
        setup_s=run['setup_s'],
        all_runs_keyframe_cameras_per_s=[r['cameras'] / r['labels_s'] for r in runs])
    if run.get('labels_cpu_s') is not None:
        result['keyframe_cameras_per_cpu_s'] = max(r['cameras'] / r['labels_cpu_s'] for r in runs)
    return result


def main(argv: List[str] = None) -> None:
    args = parse_args(argv)
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    import cv2
    cv2.setNumThreads(1)
    configs = {'ours_1_worker': 1, f'ours_{args.workers}_workers': args.workers}
    runs = {name: [] for name in configs}
    if args.pon_repo:
        runs['pon_single_process'] = []
    dirs, pon_dir = [], None
    source_root = osp.abspath(args.data_root)
    data_root = densified_dataroot(args.data_root, args.densify) if args.densify else args.data_root
    args.data_root = data_root
    try:
        for _ in range(args.repeats):
            for name, workers in configs.items():
                run = time_ours(args.data_root, args.version, workers)
                dirs.append(run.pop('out_dir'))
                runs[name].append(run)
            if args.pon_repo:
                run = time_pon(args.pon_repo, args.data_root, args.version)
                pon_dir = run.pop('out_dir')
                dirs.append(pon_dir)
                runs['pon_single_process'].append(run)
        report = dict(
            benchmark='label_conversion',
            data_root=source_root,
            version=args.version,
            densify_m=args.densify,
            repeats=args.repeats,
            cpu_count=os.cpu_count(),
            platform=platform.platform(),
            python=platform.python_version(),
            numpy=np.__version__,
            results={
                name: best(name_runs)
                for name, name_runs in runs.items()
            })
        if args.pon_repo:
            pon_rate = report['results']['pon_single_process']['keyframe_cameras_per_s']
            report['speedup_vs_pon'] = {
                name: report['results'][name]['keyframe_cameras_per_s'] / pon_rate
                for name in configs
            }
            report['speedup_vs_pon']['ours_1_worker_per_cpu_s'] = (
                report['results']['ours_1_worker']['keyframe_cameras_per_cpu_s'] /
                report['results']['pon_single_process']['keyframe_cameras_per_cpu_s'])
            convex = time_ours(args.data_root, args.version, 1, protocol='pon-convex')
            dirs.append(convex['out_dir'])
            report['pon_convex_vs_pon'] = mismatched_cells(convex['out_dir'], pon_dir)
    finally:
        for directory in dirs + ([data_root] if args.densify else []):
            shutil.rmtree(directory, ignore_errors=True)
    print_json_report(report, args.out)


if __name__ == '__main__':
    main()
