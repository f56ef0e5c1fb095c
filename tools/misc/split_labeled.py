"""Write labeled / unlabeled train info files per label ratio.

Labeled: every camera of the first int(p * 40) keyframes of each scene; unlabeled: the rest.

Example:
    python tools/misc/split_labeled.py data/nuscenes/semibevseg_infos_train.json \
        --ratios 0.025 0.05 0.1 0.2 0.4 0.5
"""
import argparse
import sys


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description='labeled / unlabeled splits of a train info file')
    parser.add_argument('info', help='semibevseg_infos_train.json')
    parser.add_argument('--ratios', type=float, nargs='+', required=True, help='label ratios in (0, 1]')
    parser.add_argument('--out-dir', help='default: the info file folder')
    args = parser.parse_args(argv)
    bad = [ratio for ratio in args.ratios if not 0 < ratio <= 1]
    if bad:
        parser.error(f'label ratios must lie in (0, 1], got {bad}')
    from projects.SemiBEVSeg.semibevseg.datasets.converters import split_labeled
    try:
        written = split_labeled(args.info, args.ratios, args.out_dir)
    except (FileNotFoundError, ValueError) as error:
        sys.exit(f'split_labeled.py: error: {error}')
    for name, result in written.items():
        print(f'ratio {name}: {result["num_labeled"]:,} labeled -> {result["labeled"]}; '
              f'{result["num_unlabeled"]:,} unlabeled -> {result["unlabeled"]}')


if __name__ == '__main__':
    main()
