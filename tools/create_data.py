"""Create SemiBEVSeg data: the synthetic nuScenes-format world, and BEV labels + info files from nuScenes.

Examples:
    python tools/create_data.py synthetic --out-dir data/synthetic-nuscenes
    python tools/create_data.py synthetic --out-dir data/synthetic-3way --scenes 24 --val-scenes 3 --test-scenes 3
    python tools/create_data.py nuscenes --root-path data/synthetic-nuscenes --version v1.0-mini \
        --out-dir data/synthetic-nuscenes
    python tools/create_data.py nuscenes --root-path data/nuscenes --version v1.0-trainval \
        --out-dir data/nuscenes --workers 8

nuscenes writes <out-dir>/bev_labels/<sample_data token>.png and <out-dir>/semibevseg_infos_{train,val}.json
(plus semibevseg_infos_test.json when the split has test scenes, e.g. a synthetic world generated with
--test-scenes) for the scenes of <root-path>/semibevseg_split.json if present, else PON's split; paths in the
info files are relative to --root-path, so --out-dir is usually the dataroot itself. A killed run started again with the
same arguments skips the labels already written and ends with identical output.
"""
import argparse
import json
import os.path as osp
import sys


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split('\n')[0], formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    commands = parser.add_subparsers(dest='command', required=True)

    synthetic = commands.add_parser('synthetic', help='generate the synthetic nuScenes-format world')
    synthetic.add_argument('--out-dir', required=True, help='dataroot to write')
    synthetic.add_argument('--scenes', type=int, default=None, help='number of scenes')
    synthetic.add_argument('--samples-per-scene', type=int, default=None, help='keyframes per scene')
    synthetic.add_argument(
        '--val-scenes',
        type=int,
        default=None,
        help='validation scenes of the split (default: a quarter of the non-test scenes)')
    synthetic.add_argument(
        '--test-scenes',
        type=int,
        default=0,
        help='held-out test scenes, the last ones (default 0: a train / val split only)')
    synthetic.add_argument('--seed', type=int, default=0)
    synthetic.add_argument('--workers', type=int, default=1)
    synthetic.add_argument('--version', default='v1.0-mini', help='table folder name')
    synthetic.add_argument('--no-progress', action='store_true', help='hide the progress bar (for logs)')

    nuscenes = commands.add_parser('nuscenes', help='render BEV labels and write info files')
    nuscenes.add_argument('--root-path', required=True, help='nuScenes dataroot')
    nuscenes.add_argument('--version', required=True, help='v1.0-trainval, v1.0-mini, ...')
    nuscenes.add_argument('--out-dir', required=True, help='where bev_labels/ and the info files go')
    nuscenes.add_argument('--workers', type=int, default=1, help='worker processes')
    nuscenes.add_argument(
        '--pon-convex-fill',
        action='store_true',
        help="reproduce PON's labels (convex fill of rounded vertices, corner sampling)")
    nuscenes.add_argument('--no-progress', action='store_true', help='hide the progress bar')
    nuscenes.add_argument(
        '--skip-damaged',
        action='store_true',
        help='leave out (and count) camera samples whose image or pose is missing and keyframes '
        'whose lidar sweep is, instead of stopping at the first')
    return parser.parse_args(argv)


def create_synthetic(args: argparse.Namespace) -> None:
    from projects.SemiBEVSeg.semibevseg.datasets.synthetic import (DEFAULT_SAMPLES_PER_SCENE, DEFAULT_SCENES,
                                                                   generate_synthetic_world)
    summary = generate_synthetic_world(
        args.out_dir,
        args.scenes if args.scenes is not None else DEFAULT_SCENES,
        args.samples_per_scene if args.samples_per_scene is not None else DEFAULT_SAMPLES_PER_SCENE,
        seed=args.seed,
        workers=args.workers,
        version=args.version,
        val_scenes=args.val_scenes,
        test_scenes=args.test_scenes,
        progress=not args.no_progress)
    print(json.dumps(summary, indent=2, default=str))


def create_nuscenes(args: argparse.Namespace) -> None:
    from projects.SemiBEVSeg.semibevseg.datasets.converters import convert_nuscenes
    summary = convert_nuscenes(
        args.root_path,
        args.version,
        args.out_dir,
        workers=max(1, args.workers),
        protocol='pon-convex' if args.pon_convex_fill else 'exact',
        progress=not args.no_progress,
        skip_damaged=args.skip_damaged)
    print(f'{summary["version"]} ({summary["label_protocol"]} labels): {summary["written"]} written, '
          f'{summary["already_present"]} already present' +
          (f', {summary["skipped"]} damaged samples skipped (listed above)' if summary['skipped'] else ''))
    for split, counts in summary['splits'].items():
        print(f'{split}: {counts["images"]:,} camera images ({counts["keyframes"]:,} keyframes, '
              f'{counts["scenes"]} scenes) -> {counts["info_file"]}')
    if not any(counts['images'] for counts in summary['splits'].values()):
        print(
            f'warning: no scene of the split is in {args.version} (the PON split covers v1.0-trainval)',
            file=sys.stderr)


def main(argv=None) -> None:
    from projects.SemiBEVSeg.semibevseg.fileio import DiskFullError
    args = parse_args(argv)
    try:
        if args.command == 'synthetic':
            create_synthetic(args)
        else:
            create_nuscenes(args)
    except (FileNotFoundError, ValueError, DiskFullError) as error:
        # Bad input or a full disk: one line naming the file or value (and the bytes needed), no traceback.
        sys.exit(f'{osp.basename(__file__)}: error: {error}')


if __name__ == '__main__':
    main()
