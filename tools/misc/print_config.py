"""Print a config with its whole inheritance resolved (and ``--cfg-options`` applied), as in mmdet / mmdet3d.

Examples:
    python tools/misc/print_config.py configs/semibevseg/semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py
    python tools/misc/print_config.py CONFIG --cfg-options train_dataloader.batch_size=2 --save-path full.py
"""
import argparse
import os.path as osp
import sys

from mmengine.config import DictAction


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description='Print the full config')
    parser.add_argument('config', help='config file path')
    parser.add_argument('--save-path', help='also write the full config here (.py, .json or .yaml)')
    parser.add_argument(
        '--cfg-options', nargs='+', action=DictAction, help='override config entries, e.g. model.backbone.depth=18')
    return parser.parse_args(argv)


def main(argv=None) -> str:
    """Print (and optionally save) the resolved config; returns its text."""
    args = parse_args(argv)
    from projects.SemiBEVSeg.semibevseg.engine import load_config
    from projects.SemiBEVSeg.semibevseg.fileio import write_text_atomic
    try:
        cfg = load_config(args.config, args.cfg_options)
    except (FileNotFoundError, KeyError, ValueError) as error:
        sys.exit(f'print_config.py: error: {error.args[0]}')
    text = cfg.pretty_text
    print(f'Config:\n{text}')
    if args.save_path is not None:
        suffix = osp.splitext(args.save_path)[1]
        if suffix not in ('.py', '.json', '.yaml', '.yml'):
            sys.exit(f'print_config.py: error: --save-path {args.save_path!r} must end with .py, .json or .yaml')
        content = text  # written through a string so that the file is atomic
        if suffix != '.py':
            import mmengine
            content = mmengine.dump(cfg.to_dict(), file_format=suffix.lstrip('.').replace('yml', 'yaml'))
        write_text_atomic(args.save_path, content)
        print(f'saved the config to {args.save_path}')
    return text


if __name__ == '__main__':
    main()
