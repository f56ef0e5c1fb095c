"""The synthetic world's scene split: train / val by default, plus held-out test scenes when asked."""
import json
import os.path as osp
from pathlib import Path

import pytest

from projects.SemiBEVSeg.semibevseg.datasets.converters import convert_nuscenes, load_scene_split
from projects.SemiBEVSeg.semibevseg.datasets.synthetic import SPLIT_FILENAME, generate_synthetic_world, scene_split

NAMES = [f'scene-{index:02d}' for index in range(24)]


def test_default_split_is_unchanged_and_has_no_test_entry() -> None:
    # The quickstart's default world: 8 scenes -> 6 train, 2 val, no 'test' key (its split file stays byte-identical).
    assert scene_split(NAMES[:8]) == dict(train=NAMES[:6], val=NAMES[6:8])
    assert scene_split(NAMES[:2]) == dict(train=NAMES[:1], val=NAMES[1:2])
    assert scene_split(NAMES[:1]) == dict(train=NAMES[:1], val=[])


def test_three_way_split_keeps_scene_order_and_is_disjoint() -> None:
    split = scene_split(NAMES, val_scenes=3, test_scenes=3)
    assert split == dict(train=NAMES[:18], val=NAMES[18:21], test=NAMES[21:])
    # Without val_scenes the quarter rule applies to the scenes left after the test ones.
    assert scene_split(NAMES[:10], test_scenes=2) == dict(train=NAMES[:6], val=NAMES[6:8], test=NAMES[8:10])


@pytest.mark.parametrize('arguments, message', [
    (dict(test_scenes=-1), 'must not be negative'),
    (dict(val_scenes=-2), 'must not be negative'),
    (dict(test_scenes=24), 'no training scene with test_scenes=24'),
    (dict(val_scenes=20, test_scenes=4), 'no training scene with val_scenes=20 and test_scenes=4'),
])
def test_impossible_counts_are_refused_naming_them(arguments: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        scene_split(NAMES, **arguments)


def test_bad_counts_are_refused_before_anything_is_written(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match='test_scenes=3'):
        generate_synthetic_world(str(tmp_path / 'world'), num_scenes=3, samples_per_scene=2, test_scenes=3)
    assert not osp.exists(tmp_path / 'world')


def test_world_ships_its_test_split_and_the_converter_writes_test_infos(tmp_path: Path) -> None:
    root = str(tmp_path / 'world')
    summary = generate_synthetic_world(root, num_scenes=3, samples_per_scene=2, seed=0, val_scenes=1, test_scenes=1)
    assert summary['split'] == dict(train=1, val=1, test=1)
    with open(osp.join(root, SPLIT_FILENAME)) as stream:
        shipped = json.load(stream)
    assert shipped == dict(train=['synthetic-0000'], val=['synthetic-0001'], test=['synthetic-0002'])

    converted = convert_nuscenes(root, 'v1.0-mini', root, workers=1, progress=False)
    assert {split: counts['scenes'] for split, counts in converted['splits'].items()} == dict(train=1, val=1, test=1)
    scenes = {}
    for split in ('train', 'val', 'test'):
        with open(osp.join(root, f'semibevseg_infos_{split}.json')) as stream:
            info = json.load(stream)
        assert info['metainfo']['split'] == split and len(info['data_list']) == 2 * 6
        scenes[split] = {item['scene_name'] for item in info['data_list']}
        assert all(osp.isfile(osp.join(root, item['label_path'])) for item in info['data_list'])
    assert scenes == {split: set(names) for split, names in shipped.items()}


def test_world_without_test_scenes_writes_no_test_infos(tmp_path: Path) -> None:
    root = str(tmp_path / 'world')
    generate_synthetic_world(root, num_scenes=2, samples_per_scene=2, seed=0)
    with open(osp.join(root, SPLIT_FILENAME)) as stream:
        assert 'test' not in json.load(stream)
    converted = convert_nuscenes(root, 'v1.0-mini', root, workers=1, progress=False)
    assert sorted(converted['splits']) == ['train', 'val']
    assert not osp.exists(osp.join(root, 'semibevseg_infos_test.json'))


@pytest.mark.parametrize('split, message', [
    (dict(train=['a', 'b'], val=['b']), "scene 'b' is in both 'train' and 'val'"),
    (dict(train=['a'], val=['b'], test=['a']), "scene 'a' is in both 'train' and 'test'"),
    (dict(train=['a'], val=['b'], test='c'), "'test' must be a list"),
])
def test_scene_split_file_with_overlapping_or_malformed_splits_is_refused(tmp_path: Path, split: dict,
                                                                          message: str) -> None:
    with open(tmp_path / SPLIT_FILENAME, 'w') as stream:
        json.dump(split, stream)
    with pytest.raises(ValueError, match=message):
        load_scene_split(str(tmp_path))
