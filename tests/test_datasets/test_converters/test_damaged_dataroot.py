"""The converter on a damaged nuScenes copy and a full disk: a table cut short, a missing table, a missing
image, a map expansion of the wrong version, a missing map PNG, a pose token the tables do not hold.
Each fails naming the file and token (or, with skip_damaged, skips and counts), nothing is written, and a
run on the repaired root gives the clean run's bytes; ENOSPC names the path and the bytes needed, keeps
what was written and the converter resumes afterwards."""
import glob
import json
import os
import shutil

import pytest
from simulated_full_disk import SimulatedFullDisk

from projects.SemiBEVSeg.semibevseg.datasets.converters import convert_nuscenes
from projects.SemiBEVSeg.semibevseg.fileio import DiskFullError

VERSION = 'v1.0-mini'
COPIED = ('v1.0-mini', 'maps')  # edited by the tests: real copies; everything else is linked


def damaged_copy(source: str, target: str) -> str:
    """A dataroot at ``target``: tables and maps copied, every other file a symlink to ``source``'s."""
    for directory, _, files in os.walk(source):
        relative = os.path.relpath(directory, source)
        os.makedirs(os.path.join(target, relative), exist_ok=True)
        for name in files:
            if name.startswith('semibevseg_infos') or relative.startswith('bev_labels'):
                continue
            source_file, target_file = os.path.join(directory, name), os.path.join(target, relative, name)
            if relative.split(os.sep)[0] in COPIED:
                shutil.copy2(source_file, target_file)
            else:
                os.symlink(source_file, target_file)
    return target


def outputs(root: str) -> dict:
    """Converter outputs: relative path -> bytes."""
    paths = glob.glob(os.path.join(root, 'bev_labels', '*')) + glob.glob(os.path.join(root, 'semibevseg_infos_*.json'))
    return {os.path.relpath(path, root): open(path, 'rb').read() for path in paths}


def clean_outputs(converted: dict) -> dict:
    root = converted['data_root']
    return {
        path: data
        for path, data in outputs(root).items()
        if path.startswith('bev_labels') or path in ('semibevseg_infos_train.json', 'semibevseg_infos_val.json')
    }


def convert(root: str, **kwargs) -> dict:
    return convert_nuscenes(root, VERSION, root, workers=1, progress=False, **kwargs)


def load_table(root: str, name: str) -> list:
    with open(os.path.join(root, VERSION, f'{name}.json')) as stream:
        return json.load(stream)


def save_table(root: str, name: str, records: list) -> None:
    with open(os.path.join(root, VERSION, f'{name}.json'), 'w') as stream:
        json.dump(records, stream)


def first_camera_record(root: str) -> dict:
    return next(
        record for record in load_table(root, 'sample_data')
        if record['is_key_frame'] and '/CAM_' in record['filename'])


def cut_table_short(root):
    path = os.path.join(root, VERSION, 'sample_data.json')
    data = open(path, 'rb').read()
    open(path, 'wb').write(data[:len(data) // 2])
    return ValueError, [path, 'cut short']


def remove_table(root):
    path = os.path.join(root, VERSION, 'ego_pose.json')
    os.remove(path)
    return FileNotFoundError, [path]


def remove_image(root):
    record = first_camera_record(root)
    path = os.path.join(root, record['filename'])
    os.remove(path)
    return FileNotFoundError, [path, record['token']]


def outdated_map_expansion(root):
    path = sorted(glob.glob(os.path.join(root, 'maps', 'expansion', '*.json')))[0]
    expansion = json.load(open(path))
    expansion['version'] = '1.2'
    json.dump(expansion, open(path, 'w'))
    return ValueError, [path, "'1.2'"]


def remove_map_png(root):
    path = sorted(glob.glob(os.path.join(root, 'maps', '*.png')))[0]
    os.remove(path)
    return FileNotFoundError, [path]


def dangling_ego_pose(root):
    records = load_table(root, 'sample_data')
    record = next(r for r in records if r['is_key_frame'] and '/CAM_' in r['filename'])
    record['ego_pose_token'] = 'f' * 32
    save_table(root, 'sample_data', records)
    return ValueError, [os.path.join(root, VERSION, 'ego_pose.json'), record['token'], 'f' * 32]


DAMAGES = [cut_table_short, remove_table, remove_image, outdated_map_expansion, remove_map_png, dangling_ego_pose]


def repair(root: str, source: str) -> None:
    shutil.rmtree(os.path.join(root, VERSION))
    shutil.rmtree(os.path.join(root, 'maps'))
    shutil.copytree(os.path.join(source, VERSION), os.path.join(root, VERSION))
    shutil.copytree(os.path.join(source, 'maps'), os.path.join(root, 'maps'))
    for directory, _, files in os.walk(os.path.join(source, 'samples')):
        for name in files:
            target = os.path.join(root, os.path.relpath(directory, source), name)
            if not os.path.lexists(target):
                os.symlink(os.path.join(directory, name), target)


def test_each_damage_fails_naming_file_and_token_and_the_repaired_root_converts_cleanly(
        synthetic_dataroot: str, converted_synthetic: dict, tmp_path) -> None:
    root = damaged_copy(synthetic_dataroot, str(tmp_path / 'root'))
    for damage in DAMAGES:
        error_type, names = damage(root)
        with pytest.raises(error_type) as error:
            convert(root)
        for name in names:
            assert name in str(error.value), (damage.__name__, str(error.value))
        assert outputs(root) == {} and not os.path.exists(os.path.join(root, 'bev_labels')), damage.__name__
        repair(root, synthetic_dataroot)
    convert(root)
    assert outputs(root) == clean_outputs(converted_synthetic)


def test_skip_damaged_counts_and_names_the_skipped_samples(synthetic_dataroot: str, converted_synthetic: dict, tmp_path,
                                                           capsys) -> None:
    root = damaged_copy(synthetic_dataroot, str(tmp_path / 'root'))
    _, (image_path, image_token) = remove_image(root)
    records = load_table(root, 'sample_data')
    other = [r for r in records if r['is_key_frame'] and '/CAM_' in r['filename'] and r['token'] != image_token][0]
    other['ego_pose_token'] = 'f' * 32
    save_table(root, 'sample_data', records)
    summary = convert(root, skip_damaged=True)
    assert summary['skipped'] == 2
    stderr = capsys.readouterr().err
    assert image_path in stderr and other['token'] in stderr
    listed = [
        item['sample_data_token'] for split in ('train', 'val')
        for item in json.load(open(os.path.join(root, f'semibevseg_infos_{split}.json')))['data_list']
    ]
    clean = clean_outputs(converted_synthetic)
    assert image_token not in listed and other['token'] not in listed
    assert len(listed) == sum(1 for path in clean if path.endswith('.png')) - 2
    repair(root, synthetic_dataroot)
    summary = convert(root)
    assert summary['written'] == 2 and summary['skipped'] == 0
    assert outputs(root) == clean


def test_full_disk_names_the_label_and_bytes_and_the_converter_resumes(synthetic_dataroot: str,
                                                                       converted_synthetic: dict, tmp_path,
                                                                       monkeypatch) -> None:
    root = damaged_copy(synthetic_dataroot, str(tmp_path / 'root'))
    clean = clean_outputs(converted_synthetic)
    sizes = sorted(len(data) for path, data in clean.items() if path.endswith('.png'))
    disk = SimulatedFullDisk(
        root, capacity=len(clean['bev_labels/label_protocol.json']) + 3 * sizes[-1]).install(monkeypatch)
    with pytest.raises(DiskFullError) as error:
        convert(root)
    assert '.png: it needs' in str(error.value) and 'bev_labels' in error.value.path and disk.failures == 1
    written = outputs(root)
    assert 3 <= sum(path.endswith('.png') for path in written) < sum(path.endswith('.png') for path in clean)
    assert all(clean[path] == data for path, data in written.items())  # complete labels only, no info file
    assert not glob.glob(os.path.join(root, 'bev_labels', '*.tmp'))
    monkeypatch.undo()
    convert(root)
    assert outputs(root) == clean

    # A full disk while writing an info file keeps the previous info file.
    SimulatedFullDisk(root, capacity=0).install(monkeypatch)
    with pytest.raises(DiskFullError, match='semibevseg_infos_train.json: it needs'):
        convert(root)
    assert outputs(root) == clean
    assert not glob.glob(os.path.join(root, '*.tmp'))
