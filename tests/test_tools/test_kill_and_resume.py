"""A semi-supervised run killed with SIGKILL after a checkpoint and resumed with --resume ends exactly
where an uninterrupted run of the same seed ends: teacher, student, optimizer state and iteration."""
import os
import signal
import subprocess
import sys
import time

import torch

from .semi_run_config import REPO_ROOT, write_semi_run_config

MAX_ITERS = 2


def train_command(config: str, work_dir: str, *extra: str) -> list:
    return [sys.executable, os.path.join(REPO_ROOT, 'tools', 'train.py'), config, '--work-dir', work_dir, *extra]


def run_training(config: str, work_dir: str, *extra: str) -> None:
    result = subprocess.run(
        train_command(config, work_dir, *extra), cwd=REPO_ROOT, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-4000:]


def kill_after_first_checkpoint(config: str, work_dir: str) -> None:
    log_path = f'{work_dir}.log'
    with open(log_path, 'w') as log:
        process = subprocess.Popen(
            train_command(config, work_dir),
            cwd=REPO_ROOT,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True)
    # mmengine writes `last_checkpoint` after the checkpoint file is complete.
    marker = os.path.join(work_dir, 'last_checkpoint')
    deadline = time.time() + 900
    while not (os.path.isfile(marker) and open(marker).read().strip().endswith('iter_1.pth')):
        assert process.poll() is None, open(log_path).read()[-4000:]
        assert time.time() < deadline, 'no checkpoint within 15 minutes'
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    assert not os.path.exists(os.path.join(work_dir, f'iter_{MAX_ITERS}.pth'))


def test_killed_semi_run_resumes_to_the_uninterrupted_result(converted_synthetic: dict, tmp_path) -> None:
    config = write_semi_run_config(str(tmp_path / 'semi_run.py'), converted_synthetic, max_iters=MAX_ITERS)
    straight_dir, killed_dir = str(tmp_path / 'straight'), str(tmp_path / 'killed')
    run_training(config, straight_dir)
    kill_after_first_checkpoint(config, killed_dir)
    run_training(config, killed_dir, '--resume')

    straight = torch.load(os.path.join(straight_dir, f'iter_{MAX_ITERS}.pth'), map_location='cpu')
    resumed = torch.load(os.path.join(killed_dir, f'iter_{MAX_ITERS}.pth'), map_location='cpu')
    assert resumed['meta']['iter'] == straight['meta']['iter'] == MAX_ITERS
    assert resumed['state_dict'].keys() == straight['state_dict'].keys()
    assert any(key.startswith('teacher.') for key in straight['state_dict'])
    for key, value in straight['state_dict'].items():
        assert torch.equal(resumed['state_dict'][key], value), key
    straight_state = straight['optimizer']['state']
    resumed_state = resumed['optimizer']['state']
    assert straight_state.keys() == resumed_state.keys()
    for index, slots in straight_state.items():
        for name, value in slots.items():
            assert torch.equal(torch.as_tensor(resumed_state[index][name]), torch.as_tensor(value)), (index, name)
