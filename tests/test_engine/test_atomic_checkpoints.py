"""Checkpoints are written to a temporary file and renamed: a kill during the write never leaves a half file
under a checkpoint name, last_checkpoint always names a complete one, a full disk names the path and the
bytes needed and keeps the previous checkpoints; a second SIGTERM during the preemption save is ignored."""
import os
import subprocess
import sys

import pytest
import torch
from simulated_full_disk import SimulatedFullDisk
from toy_runner import build_toy_runner

from projects.SemiBEVSeg.semibevseg.engine import AtomicLocalBackend, find_resumable_checkpoint
from projects.SemiBEVSeg.semibevseg.fileio import DiskFullError

TOY_SCRIPT = os.path.join(os.path.dirname(__file__), 'toy_runner.py')
PREEMPTED_EXIT_STATUS = 75


def run_toy(work_dir: str, mode: str, max_iters: int = 4) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, TOY_SCRIPT, work_dir, mode, str(max_iters)], capture_output=True, text=True, timeout=300)


def last_checkpoint(work_dir: str) -> str:
    with open(os.path.join(work_dir, 'last_checkpoint')) as stream:
        return stream.read().strip()


def assert_same_weights(first: str, second: str) -> None:
    a, b = torch.load(first, map_location='cpu'), torch.load(second, map_location='cpu')
    assert a['meta']['iter'] == b['meta']['iter']
    for key, value in a['state_dict'].items():
        assert torch.equal(b['state_dict'][key], value), key


def test_backend_write_on_a_full_disk_names_the_path_and_keeps_the_old_file(tmp_path, monkeypatch) -> None:
    path = str(tmp_path / 'iter_1.pth')
    backend = AtomicLocalBackend()
    backend.put(b'old checkpoint', path)
    disk = SimulatedFullDisk(str(tmp_path), capacity=100).install(monkeypatch)
    with pytest.raises(DiskFullError) as error:
        backend.put(b'x' * 1000, path)
    message = str(error.value)
    assert path in message and '1,000 bytes' in message and 'free space' in message
    assert error.value.needed == 1000 and error.value.free == 0 and disk.failures == 1
    assert open(path, 'rb').read() == b'old checkpoint'
    assert os.listdir(tmp_path) == ['iter_1.pth']  # no temporary file left


def test_full_disk_during_a_save_keeps_the_previous_checkpoint(tmp_path, monkeypatch) -> None:
    work_dir = str(tmp_path / 'work')
    runner = build_toy_runner(work_dir, max_iters=2, checkpoint=dict(max_keep_ckpts=1))
    runner.train()
    good = os.path.join(work_dir, 'iter_2.pth')
    good_bytes = open(good, 'rb').read()
    # Room for one more checkpoint file start, not a whole one.
    SimulatedFullDisk(work_dir, capacity=len(good_bytes) // 2).install(monkeypatch)
    resumed = build_toy_runner(work_dir, max_iters=3, checkpoint=dict(max_keep_ckpts=1), resume=True)
    with pytest.raises(DiskFullError, match='iter_3.pth: it needs'):
        resumed.train()
    # mmengine's hook removes the outdated checkpoint before saving the new one: nothing would be left.
    assert open(good, 'rb').read() == good_bytes
    assert last_checkpoint(work_dir) == good
    assert sorted(name for name in os.listdir(work_dir) if '.pth' in name) == ['iter_2.pth']


def test_kill_during_a_checkpoint_write_resumes_from_the_previous_one(tmp_path) -> None:
    straight_dir, killed_dir = str(tmp_path / 'straight'), str(tmp_path / 'killed')
    assert run_toy(straight_dir, 'plain').returncode == 0
    killed = run_toy(killed_dir, 'kill-mid-write')
    assert killed.returncode == -9, killed.stderr[-3000:]
    names = os.listdir(killed_dir)
    assert 'iter_1.pth' in names and 'iter_2.pth' not in names  # only a temporary file of iteration 2
    assert any(name.startswith('iter_2.pth.') and name.endswith('.tmp') for name in names)
    assert last_checkpoint(killed_dir) == os.path.join(killed_dir, 'iter_1.pth')
    assert find_resumable_checkpoint(killed_dir) == os.path.join(killed_dir, 'iter_1.pth')
    resumed = run_toy(killed_dir, 'resume')
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert_same_weights(os.path.join(straight_dir, 'iter_4.pth'), os.path.join(killed_dir, 'iter_4.pth'))


def test_second_sigterm_while_saving_is_ignored(tmp_path) -> None:
    work_dir = str(tmp_path / 'work')
    result = run_toy(work_dir, 'sigterm-twice')
    assert result.returncode == PREEMPTED_EXIT_STATUS, result.stderr[-3000:]
    assert 'received again: ignored' in result.stderr
    assert 'training preempted by SIGTERM after iteration 2' in result.stderr
    checkpoint = os.path.join(work_dir, 'iter_2.pth')
    assert last_checkpoint(work_dir) == checkpoint
    assert find_resumable_checkpoint(work_dir) == checkpoint  # complete: CRCs and structure check
    assert torch.load(checkpoint, map_location='cpu')['meta']['iter'] == 2
    assert not [name for name in os.listdir(work_dir) if name.endswith('.tmp')]
