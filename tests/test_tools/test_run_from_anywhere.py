"""The tools find the project through its installed package, not through the folder they are started from:
each runs from a directory outside the repository, without PYTHONPATH."""
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import List

REPO_ROOT = Path(__file__).resolve().parents[2]
SUP_CPU_CONFIG = REPO_ROOT / 'configs' / 'pon' / 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py'


def run_tool(tool: str, arguments: List[str], cwd: Path) -> subprocess.CompletedProcess:
    environment = {key: value for key, value in os.environ.items() if key != 'PYTHONPATH'}
    return subprocess.run([sys.executable, str(REPO_ROOT / tool), *arguments],
                          cwd=cwd,
                          env=environment,
                          capture_output=True,
                          text=True,
                          timeout=300)


def test_print_config_runs_outside_the_repository(tmp_path: Path) -> None:
    result = run_tool('tools/misc/print_config.py', [str(SUP_CPU_CONFIG), '--save-path', 'full.py'], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "type='BEVSegmentor'" in (tmp_path / 'full.py').read_text()


def test_analyze_logs_runs_outside_the_repository(tmp_path: Path) -> None:
    vis = tmp_path / 'run' / '20260101_000000' / 'vis_data'
    vis.mkdir(parents=True)
    lines = [dict(iter=10 * (i + 1), loss=1.0, time=t, data_time=0.1) for i, t in enumerate([3.0, 1.0, 1.0])]
    (vis / 'scalars.json').write_text('\n'.join(json.dumps(line) for line in lines) + '\n')
    result = run_tool('tools/analysis_tools/analyze_logs.py', ['run', '--summary'], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert 'run: 30 iterations, 1.000 s/iter' in result.stdout


def test_get_flops_loads_without_its_sibling_tools_on_the_path(tmp_path: Path) -> None:
    result = run_tool('tools/analysis_tools/get_flops.py', ['--help'], tmp_path)
    assert result.returncode == 0 and 'FLOPs and parameters' in result.stdout, result.stderr[-3000:]
