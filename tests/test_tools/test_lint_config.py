"""The lint step's configuration agrees with itself: pre-commit runs the versions of requirements/lint.txt, the
set-up installs them, setup.cfg holds the 120-column settings, and .ci/run lints before the tests."""
import configparser
import subprocess
import sys
from pathlib import Path

import yaml

REPO_ROOT = Path(__file__).resolve().parents[2]


def pinned_lint_tools() -> dict:
    lines = (REPO_ROOT / 'requirements' / 'lint.txt').read_text().splitlines()
    pins = [line.split('#')[0].strip() for line in lines if line.split('#')[0].strip()]
    return dict(pin.split('==') for pin in pins)


def test_pre_commit_hooks_run_the_pinned_versions() -> None:
    config = yaml.safe_load((REPO_ROOT / '.pre-commit-config.yaml').read_text())
    hooks = {hook['id']: repo['rev'].lstrip('v') for repo in config['repos'] for hook in repo['hooks']}
    assert hooks == pinned_lint_tools() and set(hooks) == {'flake8', 'isort', 'yapf'}


def test_setup_cfg_keeps_120_columns_for_every_tool() -> None:
    config = configparser.ConfigParser()
    config.read(REPO_ROOT / 'setup.cfg')
    assert config['flake8']['max-line-length'] == '120'
    assert config['isort']['line_length'] == '120'
    assert config['yapf']['column_limit'] == '120' and config['yapf']['based_on_style'] == 'pep8'
    assert 'configs/*' in config['flake8']['per-file-ignores']


def test_setup_installs_the_lint_tools_and_ci_lints_before_testing() -> None:
    assert '-r requirements/lint.txt' in (REPO_ROOT / 'tools' / 'setup_env.sh').read_text()
    ci = (REPO_ROOT / '.ci' / 'run').read_text()
    assert ci.index('bash tools/setup_env.sh') < ci.index('bash tools/lint.sh') < ci.index('bash tools/run_tests.sh')


def test_lint_script_names_the_missing_tools(tmp_path: Path) -> None:
    missing = tmp_path / 'python'
    result = subprocess.run(['bash', 'tools/lint.sh'],
                            cwd=REPO_ROOT,
                            env={
                                'LINT_PYTHON': str(missing),
                                'PATH': '/usr/bin:/bin'
                            },
                            capture_output=True,
                            text=True,
                            timeout=60)
    assert result.returncode == 2 and 'tools/setup_env.sh' in result.stderr


def test_lint_script_refuses_a_python_without_the_pinned_tools(tmp_path: Path) -> None:
    # The interpreter of this test without its site-packages: none of the tools is installed there.
    python = tmp_path / 'python'
    python.write_text(f'#!/bin/sh\nexec {sys.executable} -S "$@"\n')
    python.chmod(0o755)
    result = subprocess.run(['bash', 'tools/lint.sh'],
                            cwd=REPO_ROOT,
                            env={
                                'LINT_PYTHON': str(python),
                                'PATH': '/usr/bin:/bin'
                            },
                            capture_output=True,
                            text=True,
                            timeout=60)
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'flake8==' in result.stderr and 'not installed' in result.stderr and 'setup_env.sh' in result.stderr
