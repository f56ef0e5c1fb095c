"""Broken inputs stop with a message naming the item, or are skipped and counted when configured."""
import copy
import os.path as osp

import pytest
from bev_sample_files import write_info, write_samples
from mmengine.registry import init_default_scope

from projects.SemiBEVSeg.semibevseg.datasets import LabeledUnlabeledDataset, NuScenesBEVSegDataset

PIPELINE = [dict(type='LoadBEVImage')]


def dataset(root: str, ann_file: str = 'infos.json', **kwargs) -> NuScenesBEVSegDataset:
    init_default_scope('mmdet3d')
    return NuScenesBEVSegDataset(ann_file=ann_file, data_root=root, pipeline=PIPELINE, **kwargs)


def truncate(path: str) -> None:
    with open(path, 'rb') as handle:
        data = handle.read()
    with open(path, 'wb') as handle:
        handle.write(data[:len(data) // 3])


@pytest.mark.parametrize('focal', [0.0, -630.0])
def test_non_positive_focal_length_names_the_image(tmp_path, focal: float) -> None:
    root = str(tmp_path)
    items = write_samples(root, num_samples=2)
    items[1]['cam2img'] = copy.deepcopy(items[1]['cam2img'])
    items[1]['cam2img'][0][0] = focal
    write_info(osp.join(root, 'infos.json'), items)
    with pytest.raises(ValueError, match=r'cam2img of .*samples/1.jpg.*focal lengths must be positive'):
        dataset(root)[1]


def test_unreadable_image_stops_by_default_naming_the_file(tmp_path) -> None:
    root = str(tmp_path)
    write_samples(root, num_samples=3)
    truncate(osp.join(root, 'samples', '1.jpg'))
    with pytest.raises(Exception, match='samples/1.jpg'):
        dataset(root)[1]


def test_unreadable_image_is_skipped_and_counted_when_configured(tmp_path) -> None:
    root = str(tmp_path)
    write_samples(root, num_samples=3)
    truncate(osp.join(root, 'samples', '1.jpg'))
    skipping = dataset(root, skip_unreadable=True)
    sample = skipping[1]
    assert sample['img_path'] != osp.join(root, 'samples', '1.jpg')
    assert skipping.num_skipped >= 1
    with pytest.raises(Exception, match='samples/1.jpg'):  # evaluation never drops a sample
        dataset(root, skip_unreadable=True, test_mode=True)[1]


def split_files(root: str, labeled_items: list, unlabeled_items: list) -> None:
    write_info(osp.join(root, 'labeled.json'), labeled_items, subset='labeled', label_ratio=0.5)
    write_info(osp.join(root, 'unlabeled.json'), unlabeled_items, subset='unlabeled', label_ratio=0.5)


def semi_dataset(root: str) -> LabeledUnlabeledDataset:
    init_default_scope('mmdet3d')
    return LabeledUnlabeledDataset([
        dict(type='NuScenesBEVSegDataset', ann_file='labeled.json', data_root=root, pipeline=PIPELINE),
        dict(
            type='NuScenesBEVSegDataset',
            ann_file='unlabeled.json',
            data_root=root,
            pipeline=PIPELINE,
            with_label=False)
    ],
                                   ignore_keys=['subset'])


def test_proper_split_builds(tmp_path) -> None:
    root = str(tmp_path)
    items = write_samples(root, num_samples=3)
    split_files(root, items[:1], items[1:])
    assert len(semi_dataset(root)) == 3


def test_empty_labeled_split_is_refused(tmp_path) -> None:
    root = str(tmp_path)
    items = write_samples(root, num_samples=3)
    split_files(root, [], items)
    with pytest.raises(ValueError, match=r'info file .*labeled.json lists no samples'):
        semi_dataset(root)


def test_overlapping_splits_are_refused(tmp_path) -> None:
    root = str(tmp_path)
    items = write_samples(root, num_samples=3)
    split_files(root, items[:2], items[1:])
    with pytest.raises(ValueError, match=r"share 1 camera samples, e.g. \['token1'\]"):
        semi_dataset(root)
