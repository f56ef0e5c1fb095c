"""Synthetic-world generation speed: seconds and keyframes per second for given worker counts.

Generates the world (default size unless told otherwise) into fresh temporary folders with
``generate_synthetic_world`` and reports, per worker count, wall seconds, CPU seconds (single-worker runs
only: pooled workers may start from a fork server, outside this process's accounting) and keyframes /
camera images per second. Each configuration runs ``--repeats``
times, interleaved, and the best run counts (the machine may be shared: the load average is reported).

Prints one JSON document (and writes it with ``--out``).

Examples:
    python benchmarks/synthetic_world.py
    python benchmarks/synthetic_world.py --scenes 2 --samples-per-scene 3 --workers 1
"""
import argparse
import os
import platform
import resource
import shutil
import tempfile
import time

from projects.SemiBEVSeg.semibevseg.datasets.synthetic import (DEFAULT_SAMPLES_PER_SCENE, DEFAULT_SCENES,
                                                               generate_synthetic_world)
from projects.SemiBEVSeg.semibevseg.fileio import print_json_report


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenes', type=int, default=DEFAULT_SCENES)
    parser.add_argument('--samples-per-scene', type=int, default=DEFAULT_SAMPLES_PER_SCENE)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--workers', type=int, nargs='+', default=[1, os.cpu_count() or 1])
    parser.add_argument('--repeats', type=int, default=1)
    parser.add_argument('--out', help='also write the JSON here')
    args = parser.parse_args()

    keyframes = args.scenes * args.samples_per_scene
    best = {}
    for _ in range(args.repeats):
        for workers in dict.fromkeys(args.workers):
            root = tempfile.mkdtemp(prefix='synthetic-benchmark-')
            try:
                cpu_start, wall_start = _cpu_seconds(), time.perf_counter()
                generate_synthetic_world(root, args.scenes, args.samples_per_scene, seed=args.seed, workers=workers)
                wall, cpu = time.perf_counter() - wall_start, _cpu_seconds() - cpu_start
            finally:
                shutil.rmtree(root, ignore_errors=True)
            if workers not in best or wall < best[workers]['wall_s']:
                best[workers] = dict(
                    workers=workers,
                    wall_s=round(wall, 2),
                    cpu_s=round(cpu, 2) if workers == 1 else None,
                    keyframes_per_s=round(keyframes / wall, 2),
                    camera_images_per_s=round(6 * keyframes / wall, 2))
    result = dict(
        benchmark='synthetic_world',
        scenes=args.scenes,
        samples_per_scene=args.samples_per_scene,
        keyframes=keyframes,
        camera_images=6 * keyframes,
        runs=list(best.values()),
        machine=dict(
            cpu_count=os.cpu_count(),
            load_average=[round(v, 2) for v in os.getloadavg()],
            python=platform.python_version(),
            platform=platform.platform()))
    print_json_report(result, args.out)


if __name__ == '__main__':
    main()
