"""--resume on a work dir whose latest checkpoint is truncated or corrupt falls back to the newest readable
one, warns naming the bad file and keeps it (as <name>.unreadable, so the resumed run cannot overwrite it);
with no readable checkpoint it fails naming every file it tried."""
import os
import subprocess
import sys

import pytest
import torch
from toy_runner import REPO_ROOT, TOY_CONFIG

from projects.SemiBEVSeg.semibevseg.engine import NoReadableCheckpointError, find_resumable_checkpoint

STATE = dict(meta=dict(iter=0), state_dict=dict(weight=torch.arange(4000.0)))


def write_checkpoints(work_dir, iterations) -> list:
    os.makedirs(work_dir, exist_ok=True)
    paths = []
    for iteration in iterations:
        path = os.path.join(work_dir, f'iter_{iteration}.pth')
        torch.save(dict(STATE, meta=dict(iter=iteration)), path)
        paths.append(path)
    with open(os.path.join(work_dir, 'last_checkpoint'), 'w') as stream:
        stream.write(paths[-1])
    return paths


def truncate(path: str) -> bytes:
    data = open(path, 'rb').read()
    open(path, 'wb').write(data[:len(data) // 2])
    return data[:len(data) // 2]


def flip_a_byte_of_the_weights(path: str) -> bytes:
    data = bytearray(open(path, 'rb').read())
    offset = bytes(data).index(torch.arange(4000.0)[1000:1002].numpy().tobytes())  # inside the tensor record
    data[offset] ^= 0xFF
    open(path, 'wb').write(bytes(data))
    return bytes(data)


@pytest.mark.parametrize('damage', [truncate, flip_a_byte_of_the_weights])
def test_damaged_latest_checkpoint_falls_back_to_the_previous_one(tmp_path, damage, mmengine_messages) -> None:
    paths = write_checkpoints(str(tmp_path), [1, 2, 3])
    damaged = damage(paths[-1])
    assert find_resumable_checkpoint(str(tmp_path)) == paths[1]
    assert any(f'checkpoint {paths[-1]} is unreadable' in message for message in mmengine_messages)
    assert open(f'{paths[-1]}.unreadable', 'rb').read() == damaged  # never deleted or changed
    assert not os.path.exists(paths[-1])


def test_dangling_last_checkpoint_falls_back_to_the_newest_file(tmp_path) -> None:
    paths = write_checkpoints(str(tmp_path), [1, 2])
    with open(os.path.join(tmp_path, 'last_checkpoint'), 'w') as stream:
        stream.write(str(tmp_path / 'iter_9.pth'))
    assert find_resumable_checkpoint(str(tmp_path)) == paths[1]


def test_no_readable_checkpoint_names_every_file_tried(tmp_path) -> None:
    paths = write_checkpoints(str(tmp_path), [1, 2])
    for path in paths:
        truncate(path)
    with pytest.raises(NoReadableCheckpointError) as error:
        find_resumable_checkpoint(str(tmp_path))
    assert [path for path, _ in error.value.problems] == paths[::-1]
    for path in paths:
        assert path in str(error.value)


def test_empty_work_dir_starts_from_scratch(tmp_path) -> None:
    assert find_resumable_checkpoint(str(tmp_path)) is None
    assert find_resumable_checkpoint(str(tmp_path / 'missing')) is None


def test_train_tool_fails_naming_every_unreadable_checkpoint(tmp_path) -> None:
    work_dir = str(tmp_path / 'work')
    paths = write_checkpoints(work_dir, [1, 2])
    for path in paths:
        truncate(path)
    config = os.path.join(REPO_ROOT, 'configs', 'pon', 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py')
    result = subprocess.run(
        [sys.executable,
         os.path.join(REPO_ROOT, 'tools', 'train.py'), config, '--work-dir', work_dir, '--resume'],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300)
    assert result.returncode == 1
    assert 'no readable checkpoint' in result.stderr and all(path in result.stderr for path in paths)


def train_toy(work_dir: str, *extra: str) -> subprocess.CompletedProcess:
    environment = dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.dirname(TOY_CONFIG), REPO_ROOT]))
    result = subprocess.run(
        [sys.executable,
         os.path.join(REPO_ROOT, 'tools', 'train.py'), TOY_CONFIG, '--work-dir', work_dir, *extra],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        env=environment)
    assert result.returncode == 0, result.stderr[-3000:]
    return result


def test_train_tool_resumes_past_a_truncated_latest_checkpoint(tmp_path) -> None:
    straight_dir, damaged_dir = str(tmp_path / 'straight'), str(tmp_path / 'damaged')
    train_toy(straight_dir)
    train_toy(damaged_dir, '--cfg-options', 'train_cfg.max_iters=3')
    latest = os.path.join(damaged_dir, 'iter_3.pth')
    damaged = truncate(latest)
    result = train_toy(damaged_dir, '--resume')
    output = result.stdout + result.stderr
    assert f'checkpoint {latest} is unreadable' in output
    assert f'resuming from {os.path.join(damaged_dir, "iter_2.pth")}' in output
    assert open(f'{latest}.unreadable', 'rb').read() == damaged
    straight = torch.load(os.path.join(straight_dir, 'iter_4.pth'), map_location='cpu')
    resumed = torch.load(os.path.join(damaged_dir, 'iter_4.pth'), map_location='cpu')
    for key, value in straight['state_dict'].items():
        assert torch.equal(resumed['state_dict'][key], value), key
