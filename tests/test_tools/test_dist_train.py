"""tools/dist_train.sh and tools/dist_test.sh with 2 CPU processes (gloo): the 2-process evaluation equals
the single-process evaluation of the same checkpoint (counts summed over ranks, the sample that pads the
odd split counted once)."""
import json
import math
import os
import random
import subprocess
import sys

from .semi_run_config import REPO_ROOT, write_semi_run_config


def run(command: list, **env: str) -> None:
    result = subprocess.run(
        command,
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=900,
        env={
            **os.environ, 'PYTHON': sys.executable,
            **env
        })
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]


def read_metrics(path: str) -> dict:
    with open(path) as handle:
        return json.load(handle)


def test_two_process_training_and_evaluation(converted_synthetic: dict, tmp_path) -> None:
    config = write_semi_run_config(str(tmp_path / 'semi_run.py'), converted_synthetic, max_iters=2, num_val_samples=5)
    work_dir = str(tmp_path / 'dist')
    port = str(random.randint(20000, 40000))
    run(['bash', 'tools/dist_train.sh', config, '2', '--work-dir', work_dir], PORT=port)
    checkpoint = os.path.join(work_dir, 'iter_2.pth')
    assert os.path.isfile(checkpoint)

    two_process, one_process = str(tmp_path / 'two.json'), str(tmp_path / 'one.json')
    run([
        'bash', 'tools/dist_test.sh', config, checkpoint, '2', '--work-dir',
        str(tmp_path / 'test2'), '--out-metrics', two_process
    ],
        PORT=str(int(port) + 1))
    run([
        sys.executable, 'tools/test.py', config, checkpoint, '--work-dir',
        str(tmp_path / 'test1'), '--out-metrics', one_process
    ])
    distributed, single = read_metrics(two_process), read_metrics(one_process)
    assert distributed.keys() == single.keys() and any(key.endswith('mIoU') for key in single)
    for key, value in single.items():
        if math.isnan(value):
            assert math.isnan(distributed[key]), key
        else:
            assert distributed[key] == value, key
