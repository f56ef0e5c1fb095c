"""Fixtures of the benchmark tests: run a benchmarks/ script as a user does and read its JSON report."""
import json
import os.path as osp
import subprocess
import sys
from typing import Callable

import pytest

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))


@pytest.fixture
def run_benchmark() -> Callable[..., dict]:
    """``run_benchmark('train_step.py', '--iters', '1')``: the script's printed JSON report (it must exit 0)."""

    def run(script: str, *args: str) -> dict:
        completed = subprocess.run([sys.executable, osp.join(REPO_ROOT, 'benchmarks', script), *args],
                                   cwd=REPO_ROOT,
                                   capture_output=True,
                                   text=True,
                                   timeout=600)
        assert completed.returncode == 0, completed.stderr[-2000:]
        return json.loads(completed.stdout[completed.stdout.index('{'):])

    return run
