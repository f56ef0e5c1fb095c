"""tools/demo.py on a folder of images: one panel per image, intrinsics shared, mapped or per image; bad input
(no images, a missing intrinsics entry or file) is named before anything is written."""
import json
import os.path as osp
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from mmengine.config import Config
from mmengine.registry import init_default_scope

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT / 'tools'))
import demo  # noqa: E402

PON_CPU_CONFIG = str(REPO_ROOT / 'configs' / 'pon' / 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py')


@pytest.fixture(scope='module')
def checkpoint(tmp_path_factory) -> str:
    from mmdet3d.registry import MODELS
    init_default_scope('mmdet3d')
    torch.manual_seed(0)
    model = MODELS.build(Config.fromfile(PON_CPU_CONFIG).model)
    path = tmp_path_factory.mktemp('demo_folder') / 'pon_cpu.pth'
    torch.save(dict(state_dict=model.state_dict(), meta=dict()), path)
    return str(path)


@pytest.fixture
def photos(converted_synthetic, tmp_path) -> dict:
    """Two val images copied into a folder (plus a non-image file), with their K."""
    with open(converted_synthetic['val_info']) as handle:
        items = json.load(handle)['data_list'][:2]
    folder = tmp_path / 'photos'
    folder.mkdir()
    ks = {}
    for index, item in enumerate(items):
        name = f'cam{index}.jpg'
        shutil.copy(osp.join(converted_synthetic['data_root'], item['img_path']), folder / name)
        ks[name] = item['cam2img']
    (folder / 'notes.txt').write_text('not an image')
    return dict(folder=folder, ks=ks)


def test_folder_with_a_calibration_per_image_matches_single_image_mode(photos, checkpoint, tmp_path) -> None:
    calib_dir = tmp_path / 'calib'
    calib_dir.mkdir()
    for name, K in photos['ks'].items():
        (calib_dir / f'{osp.splitext(name)[0]}.json').write_text(json.dumps(dict(cam2img=K)))
    out, probs = tmp_path / 'panels', tmp_path / 'probs'
    demo.main([
        str(photos['folder']), '--calib',
        str(calib_dir), PON_CPU_CONFIG, checkpoint, '--out',
        str(out), '--save-probs',
        str(probs)
    ])
    assert sorted(p.name for p in out.iterdir()) == ['cam0.png', 'cam1.png']
    assert sorted(p.name for p in probs.iterdir()) == ['cam0.npz', 'cam1.npz']
    single = tmp_path / 'single.npz'
    demo.main([
        str(photos['folder'] / 'cam1.jpg'), '--calib',
        str(calib_dir / 'cam1.json'), PON_CPU_CONFIG, checkpoint, '--out',
        str(tmp_path / 'single.png'), '--save-probs',
        str(single)
    ])
    assert np.array_equal(np.load(probs / 'cam1.npz')['probs'], np.load(single)['probs'])
    # Each image used its own K: the two cameras' input intrinsics differ.
    assert not np.allclose(np.load(probs / 'cam0.npz')['cam2img'], np.load(probs / 'cam1.npz')['cam2img'])


def test_one_mapping_file_gives_each_image_its_entry(photos, checkpoint, tmp_path) -> None:
    mapping = tmp_path / 'intrinsics.json'
    mapping.write_text(json.dumps(photos['ks']))
    out = tmp_path / 'panels'
    demo.main([str(photos['folder']), '--calib', str(mapping), PON_CPU_CONFIG, checkpoint, '--out', str(out)])
    assert sorted(p.name for p in out.iterdir()) == ['cam0.png', 'cam1.png']


def test_missing_intrinsics_entry_is_named_and_nothing_is_written(photos, checkpoint, tmp_path) -> None:
    mapping = tmp_path / 'intrinsics.json'
    mapping.write_text(json.dumps({'cam0.jpg': photos['ks']['cam0.jpg']}))
    out = tmp_path / 'panels'
    with pytest.raises(SystemExit, match=r"intrinsics.json' has no entry for image 'cam1.jpg'"):
        demo.main([str(photos['folder']), '--calib', str(mapping), PON_CPU_CONFIG, checkpoint, '--out', str(out)])
    calib_dir = tmp_path / 'calib'
    calib_dir.mkdir()
    (calib_dir / 'cam0.json').write_text(json.dumps(dict(cam2img=photos['ks']['cam0.jpg'])))
    with pytest.raises(SystemExit, match=r"no calibration for image '.*cam1.jpg': expected cam1.json or cam1.txt"):
        demo.main([str(photos['folder']), '--calib', str(calib_dir), PON_CPU_CONFIG, checkpoint, '--out', str(out)])
    assert not out.exists()


def test_empty_folder_is_named(checkpoint, tmp_path) -> None:
    empty = tmp_path / 'empty'
    empty.mkdir()
    (empty / 'readme.md').write_text('no images here')
    with pytest.raises(SystemExit, match=rf"image folder '{empty}' holds no image"):
        demo.main([
            str(empty), '--intrinsics', '1000', '1000', '800', '450', PON_CPU_CONFIG, checkpoint, '--out',
            str(tmp_path / 'panels')
        ])
    assert not (tmp_path / 'panels').exists()


def test_folder_output_must_not_be_a_file(photos, checkpoint, tmp_path) -> None:
    existing = tmp_path / 'bev.png'
    existing.write_bytes(b'x')
    with pytest.raises(SystemExit, match='must be a folder when IMAGE is a folder'):
        demo.main([
            str(photos['folder']), '--intrinsics', '1000', '1000', '800', '450', PON_CPU_CONFIG, checkpoint, '--out',
            str(existing)
        ])
    assert existing.read_bytes() == b'x'
