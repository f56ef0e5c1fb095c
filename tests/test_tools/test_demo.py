"""tools/demo.py: BEV prediction for one image, resized and K-scaled exactly as the test pipeline does, in
image and nuScenes-token mode; bad input fails with a message naming it and writes nothing."""
import json
import os
import os.path as osp
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from mmengine.config import Config
from mmengine.dataset import pseudo_collate
from mmengine.registry import init_default_scope

from projects.SemiBEVSeg.semibevseg.structures import scale_intrinsics

REPO_ROOT = Path(__file__).resolve().parents[2]
PON_CPU_CONFIG = 'configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py'
OTHER_CONFIG = 'configs/pon/pon_r18-fpn_8xb4-25e_nus-bevseg.py'  # same family, other widths and input size
SEMI_CPU_CONFIG = 'configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py'


def build_model(config: str):
    from mmdet3d.registry import MODELS
    init_default_scope('mmdet3d')
    torch.manual_seed(0)
    # torch's default initialisation: init_weights would look for the ImageNet file of the nuScenes configs.
    return MODELS.build(Config.fromfile(str(REPO_ROOT / config)).model).eval()


def save_checkpoint(model, path: Path) -> str:
    torch.save(dict(state_dict=model.state_dict(), meta=dict()), path)
    return str(path)


@pytest.fixture(scope='module')
def checkpoints(tmp_path_factory) -> dict:
    """Random-init checkpoints of the CPU PON config and of two other configs."""
    root = tmp_path_factory.mktemp('checkpoints')
    model = build_model(PON_CPU_CONFIG)
    paths = dict(pon=save_checkpoint(model, root / 'pon_cpu.pth'))
    paths['other'] = save_checkpoint(build_model(OTHER_CONFIG), root / 'pon_nus.pth')
    paths['semi'] = save_checkpoint(build_model(SEMI_CPU_CONFIG), root / 'semi_cpu.pth')
    return paths


@pytest.fixture(scope='module')
def val_item(converted_synthetic) -> dict:
    with open(converted_synthetic['val_info']) as handle:
        item = json.load(handle)['data_list'][0]
    return dict(item, image=osp.join(converted_synthetic['data_root'], item['img_path']), index=0)


def run_demo(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, OMP_NUM_THREADS='1')
    return subprocess.run([sys.executable, 'tools/demo.py', *args],
                          cwd=REPO_ROOT,
                          env=env,
                          capture_output=True,
                          text=True,
                          timeout=600)


def pipeline_probs(converted_synthetic: dict, checkpoint: str, index: int) -> np.ndarray:
    """Probabilities of the val sample through the config's own dataset and test pipeline."""
    from mmdet3d.registry import DATASETS
    model = build_model(PON_CPU_CONFIG)
    model.load_state_dict(torch.load(checkpoint)['state_dict'])
    cfg = Config.fromfile(str(REPO_ROOT / PON_CPU_CONFIG))
    dataset = DATASETS.build(dict(cfg.test_dataloader.dataset, data_root=converted_synthetic['data_root'] + '/'))
    with torch.no_grad():
        sample = model.test_step(pseudo_collate([dataset[index]]))[0]
    return sample.pred_bev_seg.probs.numpy()


def test_image_mode_matches_the_test_pipeline(converted_synthetic, checkpoints, val_item, tmp_path) -> None:
    calib = tmp_path / 'calib.json'
    calib.write_text(json.dumps(dict(cam2img=val_item['cam2img'])))
    out, probs_file = tmp_path / 'bev.png', tmp_path / 'probs.npz'
    result = run_demo(val_item['image'], '--calib', str(calib), PON_CPU_CONFIG, checkpoints['pon'], '--out', str(out),
                      '--save-probs', str(probs_file))
    assert result.returncode == 0, result.stderr[-3000:]
    assert f'wrote {out}' in result.stdout
    panel = cv2.imread(str(out))
    assert panel is not None and panel.shape[2] == 3 and panel.shape[0] > 300
    saved = np.load(probs_file)
    # 1600 x 900 -> the config's 400 x 300: K scaled per axis, as Resize3D does in the test pipeline.
    expected_K = scale_intrinsics(
        np.array(val_item['cam2img']), 400 / val_item['img_width'], 300 / val_item['img_height'])
    np.testing.assert_allclose(saved['cam2img'], expected_K, rtol=1e-9)
    assert saved['probs'].shape == (14, 196, 200)
    np.testing.assert_allclose(
        saved['probs'].astype(np.float32),
        pipeline_probs(converted_synthetic, checkpoints['pon'], val_item['index']),
        atol=2e-3)


def test_token_mode_reads_image_and_k_from_nuscenes(converted_synthetic, checkpoints, val_item, tmp_path) -> None:
    intrinsics = np.array(val_item['cam2img'])
    image_probs, token_probs = tmp_path / 'image.npz', tmp_path / 'token.npz'
    fx, fy, cx, cy = intrinsics[0, 0], intrinsics[1, 1], intrinsics[0, 2], intrinsics[1, 2]
    result = run_demo(val_item['image'], '--intrinsics', *map(str, (fx, fy, cx, cy)), PON_CPU_CONFIG,
                      checkpoints['pon'], '--out', str(tmp_path / 'a.png'), '--save-probs', str(image_probs))
    assert result.returncode == 0, result.stderr[-3000:]
    result = run_demo('--nuscenes-root', converted_synthetic['data_root'], '--version', 'v1.0-mini',
                      '--token', val_item['sample_data_token'], PON_CPU_CONFIG, checkpoints['pon'], '--out',
                      str(tmp_path / 'b.png'), '--save-probs', str(token_probs))
    assert result.returncode == 0, result.stderr[-3000:]
    np.testing.assert_allclose(np.load(token_probs)['probs'], np.load(image_probs)['probs'])
    # The converted label exists, so the token-mode panel adds the ground truth: a wider figure.
    assert cv2.imread(str(tmp_path / 'b.png')).shape[1] >= cv2.imread(str(tmp_path / 'a.png')).shape[1]


@pytest.mark.parametrize('case, expected', [
    ('missing_image', "image file not found: '{missing}'"),
    ('zero_fx', 'intrinsics must be finite and positive, got fx=0.0'),
    ('negative_cy', 'intrinsics must be finite and positive, got cy=-450.0'),
    ('other_config', 'tensors of different shape'),
    ('semi_checkpoint', 'weights missing'),
    ('unknown_token', "--token 'not-a-token' is not a sample_data token"),
])
def test_bad_input_fails_with_a_message_naming_it(case, expected, converted_synthetic, checkpoints, val_item,
                                                  tmp_path) -> None:
    out = tmp_path / 'bev.png'
    missing = str(tmp_path / 'missing.jpg')
    image, intrinsics, checkpoint = val_item['image'], ['1266', '1266', '800', '450'], checkpoints['pon']
    camera = ['--intrinsics'] + intrinsics
    if case == 'missing_image':
        image = missing
    elif case == 'zero_fx':
        camera = ['--intrinsics', '0', '1266', '800', '450']
    elif case == 'negative_cy':
        camera = ['--intrinsics', '1266', '1266', '800', '-450']
    elif case == 'other_config':
        checkpoint = checkpoints['other']
    elif case == 'semi_checkpoint':
        checkpoint = checkpoints['semi']
    if case == 'unknown_token':
        args = ['--nuscenes-root', converted_synthetic['data_root'], '--version', 'v1.0-mini', '--token', 'not-a-token']
    else:
        args = [image] + camera
    result = run_demo(*args, PON_CPU_CONFIG, checkpoint, '--out', str(out))
    assert result.returncode != 0
    assert result.stderr.startswith('demo.py: error: '), result.stderr[-2000:]
    assert expected.format(missing=missing) in result.stderr
    if case in ('other_config', 'semi_checkpoint'):
        assert checkpoint in result.stderr and PON_CPU_CONFIG in result.stderr
    assert 'Traceback' not in result.stderr
    assert not out.exists()  # nothing written on failure


def test_calibration_file_formats(tmp_path) -> None:
    sys.path.insert(0, str(REPO_ROOT / 'tools'))
    from demo import DemoInputError, read_calibration
    K = [[1000.0, 0.0, 640.0], [0.0, 990.0, 360.0], [0.0, 0.0, 1.0]]
    (tmp_path / 'k.txt').write_text(' '.join(str(v) for row in K for v in row))
    (tmp_path / 'p.txt').write_text(' '.join(str(v) for row in K for v in row + [0.0]))
    (tmp_path / 'k.json').write_text(json.dumps(K))
    (tmp_path / 'nus.json').write_text(json.dumps(dict(camera_intrinsic=K)))
    for name in ('k.txt', 'k.json', 'nus.json'):
        np.testing.assert_array_equal(read_calibration(str(tmp_path / name)), K)
    # A 3 x 4 projection row-major: the left 3 x 3 block is K.
    np.testing.assert_array_equal(read_calibration(str(tmp_path / 'p.txt')), K)
    (tmp_path / 'bad.txt').write_text('1 2 3')
    with pytest.raises(DemoInputError, match='holds 3 numbers'):
        read_calibration(str(tmp_path / 'bad.txt'))
    with pytest.raises(DemoInputError, match='calibration file not found'):
        read_calibration(str(tmp_path / 'none.json'))


def test_semi_supervised_checkpoint_predicts_with_either_branch(checkpoints, val_item, tmp_path) -> None:
    camera = ['--intrinsics', '1266', '1266', '800', '450']
    for branch in ('teacher', 'student'):
        out = tmp_path / f'{branch}.png'
        result = run_demo(val_item['image'], *camera, SEMI_CPU_CONFIG, checkpoints['semi'], '--out', str(out),
                          '--branch', branch)
        assert result.returncode == 0, result.stderr[-3000:]
        assert out.is_file()
    result = run_demo(val_item['image'], *camera, PON_CPU_CONFIG, checkpoints['pon'], '--out', str(tmp_path / 'x.png'),
                      '--branch', 'teacher')
    assert result.returncode != 0 and '--branch teacher needs a semi-supervised config' in result.stderr
