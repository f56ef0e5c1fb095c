"""A few hand-written camera samples on disk (JPEG + label PNG + info file) for dataset/transform tests."""
import json
import os
import os.path as osp
from typing import List

import cv2
import numpy as np

from projects.SemiBEVSeg.semibevseg.datasets.info_files import LABEL_STAMP_NAME, label_stamp
from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES, BEVGrid, encode_bev_label

K = [[630.0, 0.0, 400.0], [0.0, 620.0, 230.0], [0.0, 0.0, 1.0]]


def sample_label(index: int, grid: BEVGrid = BEVGrid()) -> np.ndarray:
    """A label whose bits depend on the sample index, so a mixed-up file is detectable."""
    labels = np.zeros((len(BEV_CLASSES), ) + grid.shape, dtype=bool)
    labels[index % len(BEV_CLASSES), :, :index + 10] = True
    labels[0, 5:50, 20:40] = True
    invalid = np.zeros(grid.shape, dtype=bool)
    invalid[-index - 1:] = True
    return encode_bev_label(labels, invalid)


def write_samples(root: str, num_samples: int = 3, width: int = 800, height: int = 450) -> List[dict]:
    """Write images, labels, a label stamp and ``infos.json`` under ``root``; return the info items."""
    os.makedirs(osp.join(root, 'samples'), exist_ok=True)
    os.makedirs(osp.join(root, 'bev_labels'), exist_ok=True)
    items = []
    for index in range(num_samples):
        image = np.full((height, width, 3), 40 * index, dtype=np.uint8)
        image[:, :width // 2, 2] = 200
        cv2.imwrite(osp.join(root, 'samples', f'{index}.jpg'), image)
        cv2.imwrite(osp.join(root, 'bev_labels', f'token{index}.png'), sample_label(index))
        items.append(
            dict(
                sample_data_token=f'token{index}',
                sample_token=f'sample{index}',
                scene_name='scene-0001',
                keyframe_index=index,
                camera='CAM_FRONT',
                img_path=f'samples/{index}.jpg',
                img_width=width,
                img_height=height,
                cam2img=K,
                label_path=f'bev_labels/token{index}.png'))
    with open(osp.join(root, 'bev_labels', LABEL_STAMP_NAME), 'w') as stream:
        json.dump(label_stamp('exact', BEVGrid().to_dict(), BEV_CLASSES), stream)
    write_info(osp.join(root, 'infos.json'), items)
    return items


def write_info(path: str, items: List[dict], **metainfo) -> None:
    base = dict(
        dataset='nuscenes',
        version='v1.0-mini',
        split='train',
        classes=list(BEV_CLASSES),
        bev_grid=BEVGrid().to_dict(),
        label_protocol='exact')
    base.update(metainfo)
    with open(path, 'w') as stream:
        json.dump(dict(metainfo=base, data_list=items), stream)
