"""tools/misc/browse_dataset.py: panels of the training pipeline's output, conjoint rotation included."""
import os.path as osp
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT / 'tools' / 'misc'))
import browse_dataset  # noqa: E402

SEMI_CONFIG = str(REPO_ROOT / 'configs' / 'semibevseg' /
                  'semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')


def _data_options(converted: dict) -> list:
    root = converted['data_root'].rstrip('/') + '/'
    return [
        f'train_dataloader.dataset.datasets.0.data_root={root}',
        f'train_dataloader.dataset.datasets.0.ann_file={converted["labeled_info"]}',
        f'train_dataloader.dataset.datasets.1.data_root={root}',
        f'train_dataloader.dataset.datasets.1.ann_file={converted["unlabeled_info"]}'
    ]


def test_rotated_image_and_rotated_label_side_by_side(converted_synthetic: dict, tmp_path: Path) -> None:
    out_dir = tmp_path / 'browse'
    written = browse_dataset.main([
        SEMI_CONFIG, '--out-dir',
        str(out_dir), '--num', '3', '--force-rotation', '--cfg-options', *_data_options(converted_synthetic)
    ])
    assert len(written) == 3 and sorted(osp.basename(p) for p in written) == sorted(p.name for p in out_dir.iterdir())
    assert osp.basename(written[0]).startswith('000000_')
    labeled = cv2.imread(written[0])
    unlabeled = cv2.imread(written[-1])  # the last index of the concatenated dataset is an unlabeled sample
    assert labeled.shape[1] > unlabeled.shape[1] * 1.5  # image | label | validity against the image alone

    # The label drawn is the rotated one: a label rotated by the pipeline differs from the file's.
    from mmdet3d.registry import DATASETS
    from mmengine.registry import init_default_scope

    from projects.SemiBEVSeg.semibevseg.engine import load_config
    cfg = load_config(SEMI_CONFIG, dict(browse_dataset_options(converted_synthetic)))
    init_default_scope('mmdet3d')
    dataset_cfg = cfg.train_dataloader.dataset
    browse_dataset.prepare_pipelines(dataset_cfg, force_rotation=True)
    item = DATASETS.build(dataset_cfg)[0]
    angle = item['data_samples'].metainfo['conjoint_rotation_angle']
    assert angle != 0.0 and abs(angle) <= np.radians(35.0) + 1e-9
    browse_dataset.prepare_pipelines(dataset_cfg, force_rotation=False)
    for step in next(browse_dataset.pipelines(dataset_cfg)):
        if step['type'] == 'ConjointRotation':
            step['prob'] = 0.0
    plain = DATASETS.build(dataset_cfg)[0]
    assert plain['data_samples'].metainfo['conjoint_rotation_angle'] == 0.0
    assert not np.array_equal(item['data_samples'].gt_bev_seg.valid.numpy(),
                              plain['data_samples'].gt_bev_seg.valid.numpy())


def browse_dataset_options(converted: dict) -> list:
    return [option.split('=', 1) for option in _data_options(converted)]


def test_unwritable_out_dir_is_named(tmp_path: Path) -> None:
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    with pytest.raises(SystemExit, match=r"--out-dir '.*file/panels' cannot be written"):
        browse_dataset.main([SEMI_CONFIG, '--out-dir', str(blocker / 'panels')])
    assert [p.name for p in tmp_path.iterdir()] == ['file']


def test_out_dir_or_show_is_required() -> None:
    with pytest.raises(SystemExit):
        browse_dataset.main([SEMI_CONFIG])
