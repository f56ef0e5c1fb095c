"""tools/misc/split_labeled.py: per ratio, labeled = first int(p * 40) keyframes of each scene (all cameras),
unlabeled = the rest without label paths; deterministic, disjoint, covering; bad ratios refused."""
import json
import os.path as osp
import sys

import pytest

from projects.SemiBEVSeg.semibevseg.datasets.converters import label_ratio_name, labeled_keyframes, split_labeled

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
sys.path.insert(0, osp.join(REPO_ROOT, 'tools', 'misc'))
import split_labeled as split_labeled_tool  # noqa: E402


def train_info(path: str, num_scenes: int = 3, keyframes: int = 41) -> str:
    """A train info file shaped like nuScenes: scenes of ~40 keyframes x 6 cameras."""
    items = [
        dict(
            sample_data_token=f's{s}k{k}c{c}',
            sample_token=f's{s}k{k}',
            scene_name=f'scene-{s:04d}',
            keyframe_index=k,
            camera=f'CAM{c}',
            img_path=f'samples/{s}_{k}_{c}.jpg',
            img_width=1600,
            img_height=900,
            cam2img=[[1, 0, 0], [0, 1, 0], [0, 0, 1]],
            label_path=f'bev_labels/{s}_{k}_{c}.png') for s in range(num_scenes) for k in range(keyframes - s)
        for c in range(6)
    ]
    with open(path, 'w') as stream:
        json.dump(dict(metainfo=dict(split='train', label_protocol='exact'), data_list=items), stream)
    return path


def read(path: str) -> dict:
    with open(path) as stream:
        return json.load(stream)


def test_ratio_names_and_keyframe_counts() -> None:
    assert [label_ratio_name(p) for p in (0.025, 0.05, 0.1, 0.2, 0.4, 0.5, 1.0)] == \
        ['0.025', '0.05', '0.1', '0.2', '0.4', '0.5', '1']
    assert [labeled_keyframes(p) for p in (0.025, 0.05, 0.1, 0.2, 0.4, 0.5, 0.7)] == [1, 2, 4, 8, 16, 20, 28]


def test_splits_are_disjoint_covering_and_deterministic(tmp_path) -> None:
    info = train_info(str(tmp_path / 'semibevseg_infos_train.json'))
    items = read(info)['data_list']
    written = split_labeled(info, [0.025, 0.1, 0.5, 1.0])
    for name, keyframes in (('0.025', 1), ('0.1', 4), ('0.5', 20), ('1', 41)):
        labeled, unlabeled = read(written[name]['labeled']), read(written[name]['unlabeled'])
        assert labeled['metainfo']['subset'] == 'labeled' and unlabeled['metainfo']['subset'] == 'unlabeled'
        assert labeled['metainfo']['label_protocol'] == 'exact'
        tokens = [item['sample_data_token'] for item in labeled['data_list']]
        rest = [item['sample_data_token'] for item in unlabeled['data_list']]
        assert not set(tokens) & set(rest)
        assert sorted(tokens + rest) == sorted(item['sample_data_token'] for item in items)
        assert all(item['keyframe_index'] < keyframes for item in labeled['data_list'])
        assert all(item['keyframe_index'] >= keyframes for item in unlabeled['data_list'])
        # All cameras of a labeled keyframe are labeled; every scene contributes.
        assert len(tokens) == 6 * sum(min(keyframes, 41 - s) for s in range(3))
        assert all('label_path' not in item for item in unlabeled['data_list'])
    assert written['0.025']['labeled'].endswith('semibevseg_infos_train_labeled-0.025.json')
    before = open(written['0.1']['labeled'], 'rb').read()
    split_labeled(info, [0.1])
    assert open(written['0.1']['labeled'], 'rb').read() == before


@pytest.mark.parametrize('ratio', ['0', '-0.1', '1.5'])
def test_ratios_outside_zero_one_are_refused(tmp_path, ratio: str, capsys) -> None:
    info = train_info(str(tmp_path / 'semibevseg_infos_train.json'))
    with pytest.raises(SystemExit):
        split_labeled_tool.main([info, '--ratios', '0.1', ratio])
    assert 'label ratios must lie in (0, 1]' in capsys.readouterr().err
    assert not osp.exists(tmp_path / 'semibevseg_infos_train_labeled-0.1.json')


def test_val_or_split_files_are_refused(tmp_path) -> None:
    info = train_info(str(tmp_path / 'semibevseg_infos_train.json'))
    labeled = split_labeled(info, [0.1])['0.1']['labeled']
    with pytest.raises(ValueError, match='is not a train info file'):
        split_labeled(labeled, [0.05])


def test_split_of_the_converted_world_loads_as_datasets(converted_synthetic: dict) -> None:
    from projects.SemiBEVSeg.semibevseg.datasets import NuScenesBEVSegDataset
    root = converted_synthetic['data_root']
    labeled = NuScenesBEVSegDataset(ann_file=converted_synthetic['labeled_info'], data_root=root)
    unlabeled = NuScenesBEVSegDataset(ann_file=converted_synthetic['unlabeled_info'], data_root=root, with_label=False)
    # 3 train keyframes per scene, int(0.05 * 40) = 2 labeled.
    assert len(labeled) == 12 and len(unlabeled) == 6
    assert labeled.metainfo['label_ratio'] == 0.05
