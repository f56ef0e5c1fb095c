"""SIGTERM during training (slurm / Kubernetes preemption): tools/train.py saves a checkpoint at the next
iteration boundary and exits with status 75; `--resume` then ends bitwise equal to an uninterrupted run of
the same seed, for sup-only PON and for the semi-supervised model (teacher, student, optimizer state, EMA
ramp position, sampler position). Only the preemption saves a checkpoint before the last iteration."""
import os
import signal
import subprocess
import sys
import time

import torch

from .semi_run_config import REPO_ROOT, write_semi_run_config, write_sup_run_config

MAX_ITERS = 3
PREEMPTED_EXIT_STATUS = 75
# No checkpoint before the last iteration except the one the preemption saves.
NO_PERIODIC_CHECKPOINTS = ['--cfg-options', 'default_hooks.checkpoint.interval=1000']


def train_command(config: str, work_dir: str, *extra: str) -> list:
    return [sys.executable, os.path.join(REPO_ROOT, 'tools', 'train.py'), config, '--work-dir', work_dir, *extra]


def run_training(config: str, work_dir: str, *extra: str) -> str:
    result = subprocess.run(
        train_command(config, work_dir, *extra), cwd=REPO_ROOT, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-4000:]
    return result.stdout + result.stderr


def preempt_after_first_iteration(config: str, work_dir: str) -> int:
    """Train, send SIGTERM once iteration 1 is logged, check the exit status; the iteration checkpointed."""
    log_path = f'{work_dir}.log'
    with open(log_path, 'w') as log:
        process = subprocess.Popen(
            train_command(config, work_dir, *NO_PERIODIC_CHECKPOINTS),
            cwd=REPO_ROOT,
            stdout=log,
            stderr=subprocess.STDOUT)
    deadline = time.time() + 900
    while f'Iter(train) [1/{MAX_ITERS}]' not in open(log_path).read():
        assert process.poll() is None, open(log_path).read()[-4000:]
        assert time.time() < deadline, 'iteration 1 not logged within 15 minutes'
        time.sleep(0.1)
    process.send_signal(signal.SIGTERM)
    status = process.wait(timeout=900)
    log_text = open(log_path).read()
    assert status == PREEMPTED_EXIT_STATUS, log_text[-4000:]
    assert 'training preempted by SIGTERM' in log_text
    with open(os.path.join(work_dir, 'last_checkpoint')) as stream:
        checkpoint = stream.read().strip()
    saved = torch.load(checkpoint, map_location='cpu')
    iteration = saved['meta']['iter']
    assert os.path.basename(checkpoint) == f'iter_{iteration}.pth' and 1 <= iteration < MAX_ITERS
    assert sorted(name for name in os.listdir(work_dir) if name.endswith('.pth')) == [f'iter_{iteration}.pth']
    return iteration


def assert_same_final_state(straight_dir: str, resumed_dir: str) -> dict:
    straight = torch.load(os.path.join(straight_dir, f'iter_{MAX_ITERS}.pth'), map_location='cpu')
    resumed = torch.load(os.path.join(resumed_dir, f'iter_{MAX_ITERS}.pth'), map_location='cpu')
    assert resumed['meta']['iter'] == straight['meta']['iter'] == MAX_ITERS
    assert resumed['state_dict'].keys() == straight['state_dict'].keys()
    for key, value in straight['state_dict'].items():
        assert torch.equal(resumed['state_dict'][key], value), key
    straight_state, resumed_state = straight['optimizer']['state'], resumed['optimizer']['state']
    assert straight_state.keys() == resumed_state.keys()
    for index, slots in straight_state.items():
        for name, value in slots.items():
            assert torch.equal(torch.as_tensor(resumed_state[index][name]), torch.as_tensor(value)), (index, name)
    return straight


def check_preempt_and_resume(config: str, tmp_path) -> dict:
    straight_dir, preempted_dir = str(tmp_path / 'straight'), str(tmp_path / 'preempted')
    run_training(config, straight_dir, *NO_PERIODIC_CHECKPOINTS)
    iteration = preempt_after_first_iteration(config, preempted_dir)
    output = run_training(config, preempted_dir, '--resume', *NO_PERIODIC_CHECKPOINTS)
    assert f'iter_{iteration}.pth' in output  # resumed from the preemption checkpoint
    return assert_same_final_state(straight_dir, preempted_dir)


def test_preempted_sup_only_run_resumes_to_the_uninterrupted_result(converted_synthetic: dict, tmp_path) -> None:
    config = write_sup_run_config(str(tmp_path / 'sup_run.py'), converted_synthetic, max_iters=MAX_ITERS)
    check_preempt_and_resume(config, tmp_path)


def test_preempted_semi_run_resumes_to_the_uninterrupted_result(converted_synthetic: dict, tmp_path) -> None:
    config = write_semi_run_config(str(tmp_path / 'semi_run.py'), converted_synthetic, max_iters=MAX_ITERS)
    straight = check_preempt_and_resume(config, tmp_path)
    assert any(key.startswith('teacher.') for key in straight['state_dict'])
