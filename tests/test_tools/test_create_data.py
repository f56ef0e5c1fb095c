"""tools/create_data.py nuscenes: counts, resumability after SIGKILL, and bad input named by path."""
import os
import os.path as osp
import shutil
import signal
import subprocess
import sys
import time

import pytest
from conftest import link_dataroot

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
sys.path.insert(0, osp.join(REPO_ROOT, 'tools'))
import create_data  # noqa: E402

NUM_CAMERAS = 36  # 2 scenes x 3 keyframes x 6 cameras in the test world


def output_files(root: str) -> dict:
    """Bytes of everything the converter writes: labels, label stamp, info files."""
    files = {
        name: open(osp.join(root, name), 'rb').read()
        for name in ('semibevseg_infos_train.json', 'semibevseg_infos_val.json') if osp.exists(osp.join(root, name))
    }
    label_dir = osp.join(root, 'bev_labels')
    for name in sorted(os.listdir(label_dir)):
        with open(osp.join(label_dir, name), 'rb') as stream:
            files[f'bev_labels/{name}'] = stream.read()
    return files


def test_prints_counts_and_writes_infos(synthetic_dataroot: str, tmp_path, capsys) -> None:
    root = link_dataroot(synthetic_dataroot, str(tmp_path / 'root'))
    create_data.main(['nuscenes', '--root-path', root, '--version', 'v1.0-mini', '--out-dir', root, '--no-progress'])
    out = capsys.readouterr().out
    assert f'{NUM_CAMERAS} written, 0 already present' in out
    assert 'train: 18 camera images (3 keyframes, 1 scenes)' in out
    assert 'val: 18 camera images (3 keyframes, 1 scenes)' in out
    # A second run finds everything in place and rewrites identical infos.
    before = output_files(root)
    create_data.main(['nuscenes', '--root-path', root, '--version', 'v1.0-mini', '--out-dir', root, '--no-progress'])
    assert f'0 written, {NUM_CAMERAS} already present' in capsys.readouterr().out
    assert output_files(root) == before


def test_run_killed_mid_way_resumes_to_identical_output(synthetic_dataroot: str, converted_synthetic: dict,
                                                        tmp_path) -> None:
    reference = output_files(converted_synthetic['data_root'])
    for attempt in range(3):
        root = link_dataroot(synthetic_dataroot, str(tmp_path / f'killed{attempt}'))
        label_dir = osp.join(root, 'bev_labels')
        process = subprocess.Popen([
            sys.executable,
            osp.join(REPO_ROOT, 'tools', 'create_data.py'), 'nuscenes', '--root-path', root, '--version', 'v1.0-mini',
            '--out-dir', root, '--workers', '2', '--no-progress'
        ],
                                   cwd=REPO_ROOT,
                                   start_new_session=True,
                                   stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
        while process.poll() is None:
            if osp.isdir(label_dir) and any(name.endswith('.png') for name in os.listdir(label_dir)):
                os.killpg(process.pid, signal.SIGKILL)  # the parent and both workers, mid-way
                break
            time.sleep(0.001)
        process.wait()
        written = [name for name in os.listdir(label_dir) if name.endswith('.png')]
        if 0 < len(written) < NUM_CAMERAS:
            break
    assert 0 < len(written) < NUM_CAMERAS, 'the run could not be killed mid-way in three attempts'
    assert not osp.exists(osp.join(root, 'semibevseg_infos_train.json'))
    # Every PNG that exists is complete (the same bytes as in an uninterrupted run).
    for name in written:
        assert output_files(root)[f'bev_labels/{name}'] == reference[f'bev_labels/{name}']
    create_data.main(['nuscenes', '--root-path', root, '--version', 'v1.0-mini', '--out-dir', root, '--no-progress'])
    assert output_files(root) == reference


def broken_root(synthetic_dataroot: str, target: str, missing: str) -> str:
    """A linked copy of the world in which the dataroot-relative file ``missing`` does not exist."""
    root = link_dataroot(synthetic_dataroot, target)
    parts = missing.split('/')
    for depth in range(1, len(parts)):
        # Replace the linked folder on the way by a real one of links, one level at a time.
        folder = osp.join(root, *parts[:depth])
        source = os.readlink(folder)
        os.remove(folder)
        link_dataroot(source, folder)
    os.remove(osp.join(root, missing))
    return root


def first_file(root: str, folder: str, suffix: str) -> str:
    return f'{folder}/{sorted(name for name in os.listdir(osp.join(root, folder)) if name.endswith(suffix))[0]}'


@pytest.mark.parametrize('missing', [
    'v1.0-mini/sample_annotation.json', 'maps/expansion/*.json', 'maps/*.png', 'samples/CAM_FRONT/*.jpg',
    'samples/LIDAR_TOP/*.pcd.bin'
])
def test_missing_input_stops_with_its_path(synthetic_dataroot: str, tmp_path, missing: str, capsys) -> None:
    if '*' in missing:
        folder, suffix = missing.split('/*')
        missing = first_file(synthetic_dataroot, folder, suffix)
    root = broken_root(synthetic_dataroot, str(tmp_path / 'root'), missing)
    with pytest.raises(SystemExit) as error:
        create_data.main(
            ['nuscenes', '--root-path', root, '--version', 'v1.0-mini', '--out-dir', root, '--no-progress'])
    assert osp.join(root, missing) in str(error.value)
    assert not osp.exists(osp.join(root, 'semibevseg_infos_train.json'))


def test_unknown_version_and_truncated_lidar_are_named(synthetic_dataroot: str, tmp_path) -> None:
    root = link_dataroot(synthetic_dataroot, str(tmp_path / 'root'))
    with pytest.raises(SystemExit, match=r"unknown nuScenes version 'v1.0-trainval'.*v1.0-trainval does not exist"):
        create_data.main(['nuscenes', '--root-path', root, '--version', 'v1.0-trainval', '--out-dir', root])
    lidar = first_file(synthetic_dataroot, 'samples/LIDAR_TOP', '.pcd.bin')
    root = broken_root(synthetic_dataroot, str(tmp_path / 'cut'), lidar)
    with open(osp.join(synthetic_dataroot, lidar), 'rb') as stream:
        data = stream.read()
    with open(osp.join(root, lidar), 'wb') as stream:
        stream.write(data[:-7])
    with pytest.raises(SystemExit, match=f'lidar file {osp.join(root, lidar)} has .* bytes'):
        create_data.main(
            ['nuscenes', '--root-path', root, '--version', 'v1.0-mini', '--out-dir', root, '--no-progress'])


def test_labels_of_another_protocol_in_the_same_folder_are_refused(converted_synthetic: dict, tmp_path) -> None:
    root = str(tmp_path / 'root')
    shutil.copytree(converted_synthetic['data_root'], root, symlinks=True)
    with pytest.raises(SystemExit, match='already holds labels made with'):
        create_data.main([
            'nuscenes', '--root-path', root, '--version', 'v1.0-mini', '--out-dir', root, '--pon-convex-fill',
            '--no-progress'
        ])


def test_synthetic_subcommand_reaches_the_generator(tmp_path) -> None:
    # Generation itself is covered by tests/test_datasets/test_synthetic; here the arguments must arrive
    # (a world needs two keyframes per scene: the generator's own check answers before any rendering).
    with pytest.raises(SystemExit, match='samples_per_scene must be at least 2, got 1'):
        create_data.main(
            ['synthetic', '--out-dir',
             str(tmp_path / 'world'), '--scenes', '1', '--samples-per-scene', '1'])
    args = create_data.parse_args(['synthetic', '--out-dir', 'x'])
    assert (args.scenes, args.samples_per_scene, args.seed, args.version) == (None, None, 0, 'v1.0-mini')


def test_outdated_map_expansion_is_named(synthetic_dataroot: str, tmp_path) -> None:
    import json
    expansion = first_file(synthetic_dataroot, 'maps/expansion', '.json')
    root = broken_root(synthetic_dataroot, str(tmp_path / 'root'), expansion)
    with open(osp.join(synthetic_dataroot, expansion)) as stream:
        content = json.load(stream)
    content['version'] = '1.0'
    with open(osp.join(root, expansion), 'w') as stream:
        json.dump(content, stream)
    with pytest.raises(SystemExit, match=f'map expansion file {osp.join(root, expansion)} could not be loaded'):
        create_data.main(
            ['nuscenes', '--root-path', root, '--version', 'v1.0-mini', '--out-dir', root, '--no-progress'])
