"""NuScenesBEVSegDataset: samples with K as a matrix, labels decoded, unlabeled samples never touch labels,
and info files that do not match the labels on disk are refused by name."""
import os
import os.path as osp

import numpy as np
import pytest
import torch
from bev_sample_files import K, sample_label, write_info, write_samples
from mmengine.registry import init_default_scope

from projects.SemiBEVSeg.semibevseg.datasets import NuScenesBEVSegDataset
from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES, decode_bev_label

init_default_scope('mmdet3d')  # the configs' default_scope, so pipelines find the project's transforms

PIPELINE = [
    dict(type='LoadBEVImage'),
    dict(type='LoadBEVLabel'),
    dict(type='Resize3D', scale=(400, 300), keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]


def test_labeled_sample_carries_image_matrix_k_and_decoded_label(tmp_path) -> None:
    write_samples(str(tmp_path))
    dataset = NuScenesBEVSegDataset(ann_file='infos.json', data_root=str(tmp_path), pipeline=PIPELINE)
    assert len(dataset) == 3
    assert dataset.metainfo['classes'] == BEV_CLASSES
    assert len(dataset.metainfo['palette']) == len(BEV_CLASSES)
    info = dataset.get_data_info(1)
    assert isinstance(info['cam2img'], np.ndarray) and info['cam2img'].dtype == np.float64
    np.testing.assert_array_equal(info['cam2img'], K)
    sample = dataset[1]
    img = sample['inputs']['img']
    assert img.dtype == torch.uint8 and tuple(img.shape) == (3, 300, 400)
    data_sample = sample['data_samples']
    # 800 x 450 -> 400 x 300: row 0 of K scaled by 0.5, row 1 by 2/3.
    np.testing.assert_allclose(data_sample.metainfo['cam2img'],
                               [[315.0, 0.0, 200.0], [0.0, 620.0 * 2 / 3, 230.0 * 2 / 3], [0, 0, 1]])
    assert data_sample.metainfo['img_shape'] == (300, 400)
    assert data_sample.metainfo['ori_shape'] == (450, 800)
    assert data_sample.metainfo['is_labeled'] is True
    assert data_sample.metainfo['sample_data_token'] == 'token1'
    assert data_sample.metainfo['keyframe_index'] == 1
    labels, valid = decode_bev_label(sample_label(1))
    assert data_sample.gt_bev_seg.label.dtype == torch.bool
    np.testing.assert_array_equal(data_sample.gt_bev_seg.label.numpy(), labels)
    np.testing.assert_array_equal(data_sample.gt_bev_seg.valid.numpy(), valid[None])


def test_unlabeled_dataset_never_opens_a_label_file(tmp_path) -> None:
    items = write_samples(str(tmp_path))
    for item in items:
        del item['label_path']
    write_info(str(tmp_path / 'unlabeled.json'), items, subset='unlabeled', label_ratio=0.1)
    # Remove every label: an unlabeled dataset (same pipeline with LoadBEVLabel) must still load.
    for name in os.listdir(tmp_path / 'bev_labels'):
        os.remove(tmp_path / 'bev_labels' / name)
    dataset = NuScenesBEVSegDataset(
        ann_file='unlabeled.json', data_root=str(tmp_path), with_label=False, pipeline=PIPELINE)
    sample = dataset[0]
    assert sample['data_samples'].metainfo['is_labeled'] is False
    assert 'gt_bev_seg' not in sample['data_samples']
    assert 'label_path' not in dataset.get_data_info(0)
    assert dataset.metainfo['subset'] == 'unlabeled'
    with pytest.raises(ValueError, match='unlabeled split'):
        NuScenesBEVSegDataset(ann_file='unlabeled.json', data_root=str(tmp_path), pipeline=PIPELINE)


def test_missing_label_file_is_refused_at_load(tmp_path) -> None:
    write_samples(str(tmp_path))
    os.remove(tmp_path / 'bev_labels' / 'token2.png')
    with pytest.raises(FileNotFoundError, match=r'infos\.json.*token2\.png'):
        NuScenesBEVSegDataset(ann_file='infos.json', data_root=str(tmp_path))


def test_info_with_other_grid_or_classes_is_refused(tmp_path) -> None:
    items = write_samples(str(tmp_path))
    coarse_grid = dict(x_min=-25.0, x_max=25.0, z_min=1.0, z_max=50.0, resolution=0.5)
    write_info(str(tmp_path / 'coarse.json'), items, bev_grid=coarse_grid)
    with pytest.raises(ValueError, match=r'coarse\.json has bev_grid'):
        NuScenesBEVSegDataset(ann_file='coarse.json', data_root=str(tmp_path))
    write_info(str(tmp_path / 'classes.json'), items, classes=list(BEV_CLASSES[:13]))
    with pytest.raises(ValueError, match=r'classes\.json has classes'):
        NuScenesBEVSegDataset(ann_file='classes.json', data_root=str(tmp_path))


def test_labels_of_another_protocol_are_refused(tmp_path) -> None:
    items = write_samples(str(tmp_path))
    write_info(str(tmp_path / 'pon.json'), items, label_protocol='pon-convex')
    with pytest.raises(ValueError, match=r'label_protocol\.json.*do not match info file .*pon\.json'):
        NuScenesBEVSegDataset(ann_file='pon.json', data_root=str(tmp_path))


def test_item_without_label_path_is_refused_for_a_labeled_dataset(tmp_path) -> None:
    items = write_samples(str(tmp_path))
    del items[1]['label_path']
    write_info(str(tmp_path / 'infos.json'), items)
    with pytest.raises(ValueError, match=r"data_list\[1\] lacks \['label_path'\]"):
        NuScenesBEVSegDataset(ann_file='infos.json', data_root=str(tmp_path))


def test_missing_info_file_names_the_path(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match=osp.join(str(tmp_path), 'nope.json')):
        NuScenesBEVSegDataset(ann_file='nope.json', data_root=str(tmp_path))


def test_converted_synthetic_world_loads_with_and_without_labels(converted_synthetic: dict) -> None:
    root = converted_synthetic['data_root']
    labeled = NuScenesBEVSegDataset(ann_file=converted_synthetic['train_info'], data_root=root, pipeline=PIPELINE)
    sample = labeled[0]
    assert tuple(sample['inputs']['img'].shape) == (3, 300, 400)
    label = sample['data_samples'].gt_bev_seg
    assert label.label.shape == (14, 196, 200) and label.valid.any() and label.label.any()
    unlabeled = NuScenesBEVSegDataset(
        ann_file=converted_synthetic['unlabeled_info'], data_root=root, with_label=False, pipeline=PIPELINE)
    assert 'gt_bev_seg' not in unlabeled[0]['data_samples']
