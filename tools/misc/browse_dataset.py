"""Draw what a config's data pipeline produces: the image the network gets beside its (rotated) BEV label.

Each panel shows the pipeline's output image (resized; warped when conjoint rotation fired), the BEV label in
the project palette (invalid cells black, camera at the bottom looking up), the validity mask and the
rotation angle. Unlabeled samples of a semi-supervised config show the image only.

Examples:
    python tools/misc/browse_dataset.py \
        configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py \
        --out-dir work_dirs/browse_dataset --num 8
    python tools/misc/browse_dataset.py CONFIG --out-dir DIR --force-rotation --seed 3   # every sample rotated
    python tools/misc/browse_dataset.py CONFIG --split val --out-dir DIR
"""
import argparse
import math
import os.path as osp
import sys
from typing import Iterable, List

import numpy as np
from mmengine.config import Config, DictAction

ROTATION_KEYS = ('conjoint_rotation_angle', )


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description="Panels of a config's pipeline output (image | label | validity)")
    parser.add_argument('config', help='config file')
    parser.add_argument('--out-dir', help='folder for the panels (required unless --show)')
    parser.add_argument('--split', choices=['train', 'val', 'test'], default='train', help='which dataloader')
    parser.add_argument('--num', type=int, default=8, help='number of samples, spread evenly over the dataset')
    parser.add_argument('--seed', type=int, default=0, help='seed of the random augmentations')
    parser.add_argument('--force-rotation', action='store_true', help='apply ConjointRotation to every sample')
    parser.add_argument('--show', action='store_true', help='also show each panel in a window')
    parser.add_argument('--cfg-options', nargs='+', action=DictAction, help='override config entries')
    args = parser.parse_args(argv)
    if args.num < 1:
        parser.error(f'--num must be at least 1, got {args.num}')
    if args.out_dir is None and not args.show:
        parser.error('give --out-dir DIR, --show, or both')
    return args


def pipelines(dataset_cfg) -> Iterable[list]:
    """Every ``pipeline`` list of a dataset config, nested ones (ConcatDataset, wrappers) included."""
    if isinstance(dataset_cfg, dict):
        if isinstance(dataset_cfg.get('pipeline'), list):
            yield dataset_cfg['pipeline']
        for key in ('dataset', 'datasets'):
            children = dataset_cfg.get(key)
            for child in children if isinstance(children, list) else [children]:
                yield from pipelines(child)


def prepare_pipelines(dataset_cfg, force_rotation: bool) -> None:
    """Record the rotation angle in each sample's metainfo; with ``force_rotation`` rotate every sample."""
    from projects.SemiBEVSeg.semibevseg.datasets.transforms.pack_bev_seg_inputs import DEFAULT_META_KEYS
    for pipeline in pipelines(dataset_cfg):
        for step in pipeline:
            if step.get('type') == 'PackBEVSegInputs':
                keys = tuple(step.get('meta_keys', DEFAULT_META_KEYS))
                step['meta_keys'] = keys + tuple(key for key in ROTATION_KEYS if key not in keys)
            elif step.get('type') == 'ConjointRotation' and force_rotation:
                step['prob'] = 1.0


def sample_panel(item: dict) -> np.ndarray:
    """The panel of one pipeline output (``inputs`` / ``data_samples`` as ``PackBEVSegInputs`` packs them)."""
    from projects.SemiBEVSeg.semibevseg.visualization import draw_pipeline_panel
    sample = item['data_samples']
    img = item['inputs']['img']
    image = np.ascontiguousarray(img.numpy().transpose(1, 2, 0)[..., ::-1])  # BGR -> RGB
    meta = sample.metainfo
    angle = meta.get('conjoint_rotation_angle')
    name = meta.get('sample_data_token') or osp.basename(meta.get('img_path', ''))
    parts = [str(name), meta.get('camera', '')]
    parts.append('no rotation step' if angle is None else f'rotation {math.degrees(angle):+.1f} deg')
    if 'gt_bev_seg' in sample:
        gt = sample.gt_bev_seg
        title = '   '.join(p for p in parts if p) + '   |   BEV label (invalid black)   |   validity'
        return draw_pipeline_panel(image, gt.label.numpy(), gt.valid.numpy(), title=title)
    return draw_pipeline_panel(image, title='   '.join(p for p in parts if p) + '   |   unlabeled')


def main(argv=None) -> List[str]:
    """Write (and/or show) the panels; returns the written paths."""
    args = parse_args(argv)
    from mmdet3d.registry import DATASETS
    from mmengine.registry import init_default_scope
    from mmengine.runner import set_random_seed

    import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
    from projects.SemiBEVSeg.semibevseg.engine import load_config
    from projects.SemiBEVSeg.semibevseg.visualization import ensure_writable_dir, write_image_atomic
    try:
        cfg: Config = load_config(args.config, args.cfg_options)
    except (FileNotFoundError, KeyError, ValueError) as error:
        sys.exit(f'browse_dataset.py: error: {error.args[0]}')
    loader = cfg.get(f'{args.split}_dataloader')
    if not loader or not loader.get('dataset'):
        sys.exit(f'browse_dataset.py: error: {args.config} has no {args.split}_dataloader.dataset')
    if args.out_dir is not None:
        try:
            ensure_writable_dir(args.out_dir, '--out-dir')
        except OSError as error:
            sys.exit(f'browse_dataset.py: error: {error}')
    init_default_scope(cfg.get('default_scope', 'mmdet3d'))
    dataset_cfg = loader.dataset
    prepare_pipelines(dataset_cfg, args.force_rotation)
    set_random_seed(args.seed)
    try:
        dataset = DATASETS.build(dataset_cfg)
    except (FileNotFoundError, ValueError) as error:
        sys.exit(f'browse_dataset.py: error: {error}')
    if len(dataset) == 0:
        sys.exit(f'browse_dataset.py: error: the {args.split} dataset of {args.config} is empty')
    written = []
    visualizer = None
    for index in np.unique(np.linspace(0, len(dataset) - 1, min(args.num, len(dataset))).round().astype(int)):
        item = dataset[int(index)]
        panel = sample_panel(item)
        token = str(item['data_samples'].metainfo.get('sample_data_token') or 'sample')
        if args.out_dir is not None:
            path = osp.join(args.out_dir, f'{int(index):06d}_{token}.png')
            write_image_atomic(path, panel)
            written.append(path)
            print(path)
        if args.show:
            if visualizer is None:
                from mmengine.visualization import Visualizer
                visualizer = Visualizer(name=f'browse_dataset_{id(args)}')
            visualizer.show(panel, win_name=f'{int(index):06d}', wait_time=0)
    return written


if __name__ == '__main__':
    main()
