"""Draw converted BEV labels next to their camera images, to check at a glance that labels are right.

Each panel: the camera image, the BEV labels in the project palette (invalid cells black, the camera at
the bottom centre looking up), the validity mask (white valid, black invalid), and a colour legend.

Example:
    python tools/misc/browse_labels.py data/nuscenes/semibevseg_infos_val.json --out-dir work_dirs/labels --num 20
"""
import argparse
import os
import os.path as osp
import sys
from typing import List

import cv2
import numpy as np

PANEL_HEIGHT = 392  # two screen pixels per BEV row


def legend(classes: List[str], palette: List[tuple], width: int) -> np.ndarray:
    """A strip with one colour swatch and name per class (RGB)."""
    columns, row_height = 7, 22
    rows = (len(classes) + columns - 1) // columns
    strip = np.full((rows * row_height + 6, width, 3), 255, dtype=np.uint8)
    cell = width // columns
    for index, (name, colour) in enumerate(zip(classes, palette)):
        x, y = (index % columns) * cell + 6, (index // columns) * row_height + 6
        cv2.rectangle(strip, (x, y), (x + 14, y + 14), tuple(int(c) for c in colour), -1)
        cv2.putText(strip, name, (x + 18, y + 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return strip


def label_panel(item: dict, data_root: str, classes: List[str], palette: List[tuple]) -> np.ndarray:
    """Camera image | BEV labels | validity mask, with a title and a legend; ``H x W x 3`` RGB."""
    from projects.SemiBEVSeg.semibevseg.datasets.transforms import check_encoded_image, read_bev_label
    from projects.SemiBEVSeg.semibevseg.structures import decode_bev_label
    from projects.SemiBEVSeg.semibevseg.visualization import bev_to_display, colorize_bev
    img_path = osp.join(data_root, item['img_path'])
    with open(img_path, 'rb') as stream:
        data = stream.read()
    check_encoded_image(data, img_path)
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f'image file {img_path} is not a readable image')
    image = cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    image = cv2.resize(
        image, (round(image.shape[1] * PANEL_HEIGHT / image.shape[0]), PANEL_HEIGHT), interpolation=cv2.INTER_AREA)
    labels, valid = decode_bev_label(read_bev_label(osp.join(data_root, item['label_path'])))
    scale = PANEL_HEIGHT / labels.shape[1]

    def enlarge(bev: np.ndarray) -> np.ndarray:
        bev = bev_to_display(bev)
        return cv2.resize(bev, (round(bev.shape[1] * scale), PANEL_HEIGHT), interpolation=cv2.INTER_NEAREST)

    bev = enlarge(colorize_bev(labels, valid, palette))
    mask = enlarge(np.repeat((valid * 255).astype(np.uint8)[..., None], 3, axis=2))
    gap = np.full((PANEL_HEIGHT, 8, 3), 255, dtype=np.uint8)
    body = np.concatenate([image, gap, bev, gap, mask], axis=1)
    title = np.full((28, body.shape[1], 3), 255, dtype=np.uint8)
    text = (f'{item["scene_name"]}  keyframe {item["keyframe_index"]}  {item["camera"]}  '
            f'{item["sample_data_token"]}   |   BEV labels (invalid black)   |   validity')
    cv2.putText(title, text, (6, 19), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    return np.concatenate([title, body, legend(classes, palette, body.shape[1])], axis=0)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description='PNG panels of camera image, BEV labels and validity mask')
    parser.add_argument('info', help='info file with label paths (semibevseg_infos_{train,val}.json)')
    parser.add_argument('--out-dir', required=True, help='folder for the panels')
    parser.add_argument('--num', type=int, default=10, help='number of samples, spread evenly over the file')
    parser.add_argument('--data-root', help="root of the info file's paths (default: the info file's folder)")
    args = parser.parse_args(argv)
    if args.num < 1:
        parser.error(f'--num must be at least 1, got {args.num}')
    from projects.SemiBEVSeg.semibevseg.datasets import BEV_PALETTE
    from projects.SemiBEVSeg.semibevseg.datasets.info_files import load_info_file
    try:
        info = load_info_file(args.info)
        items = info['data_list']
        if not items or 'label_path' not in items[0]:
            raise ValueError(f'{args.info} has no labeled samples (an unlabeled split?)')
        data_root = args.data_root or osp.dirname(osp.abspath(args.info))
        classes = info['metainfo'].get('classes')
        os.makedirs(args.out_dir, exist_ok=True)
        picks = np.unique(np.linspace(0, len(items) - 1, min(args.num, len(items))).round().astype(int))
        for index in picks:
            item = items[index]
            panel = label_panel(item, data_root, classes, BEV_PALETTE)
            path = osp.join(args.out_dir, f'{index:06d}_{item["scene_name"]}_{item["keyframe_index"]:03d}_'
                            f'{item["camera"]}.png')
            cv2.imwrite(path, cv2.cvtColor(panel, cv2.COLOR_RGB2BGR))
            print(path)
    except (FileNotFoundError, ValueError) as error:
        sys.exit(f'browse_labels.py: error: {error}')


if __name__ == '__main__':
    main()
