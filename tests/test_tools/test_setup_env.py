"""tools/setup_env.sh's mmcv plan (flavour, FORCE_CUDA, wheel cache key) and setup.py's requirements, no install."""
import os
import runpy
import subprocess
import sys
import unittest.mock
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO_ROOT / 'tools' / 'misc'))
import mmcv_build_plan  # noqa: E402


def plan(**overrides) -> dict:
    arguments = dict(
        torch_version='2.13.0',
        torch_cuda=None,
        cuda_available=False,
        nvcc=None,
        python_tag='cp311',
        machine='x86_64',
        cache_root='/cache')
    arguments.update(overrides)
    return mmcv_build_plan.build_plan(**arguments)


def test_cpu_torch_builds_cpu_ops_and_may_reuse_the_unkeyed_cache() -> None:
    result = plan(nvcc='/usr/local/cuda/bin/nvcc')  # nvcc does not matter for a CPU torch
    assert result['flavour'] == 'cpu' and result['force_cuda'] == '0' and result['cuda_ops'] == '0'
    assert result['cache_dir'] == '/cache/wheels/mmcv-2.1.0-torch2.13.0-cpu-cp311-x86_64'
    assert result['legacy_dir'] == '/cache/wheels/mmcv-2.1.0-torch2.13.0-cp311-x86_64'


def test_cuda_torch_with_nvcc_forces_cuda_ops_in_its_own_cache() -> None:
    result = plan(torch_cuda='12.8', cuda_available=True, nvcc='/usr/local/cuda/bin/nvcc')
    assert result['flavour'] == 'cu128' and result['force_cuda'] == '1' and result['cuda_ops'] == '1'
    assert result['cache_dir'].endswith('/mmcv-2.1.0-torch2.13.0-cu128-cp311-x86_64')
    assert result['legacy_dir'] == ''  # an old un-keyed wheel may be CPU-only: never reused here
    # The GPU need not be visible at build time (a build node): nvcc and a CUDA torch suffice.
    assert plan(torch_cuda='12.8', nvcc='/opt/cuda/bin/nvcc')['force_cuda'] == '1'


def test_cuda_torch_without_nvcc_or_gpu_gets_cpu_ops_under_a_different_key() -> None:
    result = plan(torch_cuda='12.8')
    assert result['flavour'] == 'cu128-cpuops' and result['force_cuda'] == '0'
    assert result['cache_dir'] != plan()['cache_dir'] != plan(torch_cuda='12.8', nvcc='nvcc')['cache_dir']


def test_gpu_machine_without_nvcc_is_refused_rather_than_given_cpu_ops() -> None:
    with pytest.raises(mmcv_build_plan.PlanError, match=r'nvcc.*CUDA 12\.8 toolkit'):
        plan(torch_cuda='12.8', cuda_available=True)


def test_nvcc_is_found_under_cuda_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    nvcc = tmp_path / 'bin' / 'nvcc'
    nvcc.parent.mkdir()
    nvcc.write_text('#!/bin/sh\n')
    nvcc.chmod(0o755)
    monkeypatch.setenv('PATH', '/nonexistent')
    monkeypatch.setenv('CUDA_HOME', str(tmp_path))
    assert mmcv_build_plan.find_nvcc() == str(nvcc)
    monkeypatch.delenv('CUDA_HOME')
    monkeypatch.delenv('CUDA_PATH', raising=False)
    assert mmcv_build_plan.find_nvcc() is None


def dry_run(cache_root: Path) -> str:
    env = dict(os.environ, SEMIBEVSEG_SETUP_DRY_RUN='1', SEMIBEVSEG_CACHE=str(cache_root))
    result = subprocess.run(['bash', 'tools/setup_env.sh'],
                            cwd=REPO_ROOT,
                            env=env,
                            capture_output=True,
                            text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    assert 'ERROR' not in result.stdout + result.stderr and 'NumPy' not in result.stderr
    return result.stdout.strip().splitlines()[-1]


@pytest.mark.skipif(not (REPO_ROOT / '.venv' / 'bin' / 'python').exists(), reason='needs the set-up .venv')
def test_dry_run_compiles_migrates_or_reuses(tmp_path: Path) -> None:
    import torch
    if torch.version.cuda is not None:
        pytest.skip('the migration path is for CPU builds of torch')
    wheels = tmp_path / 'wheels'
    keyed = wheels / f'mmcv-2.1.0-torch{torch.__version__.split("+")[0]}-cpu-cp{sys.version_info.major}' \
                     f'{sys.version_info.minor}-{os.uname().machine}'
    legacy = Path(str(keyed).replace('-cpu-', '-'))
    line = dry_run(tmp_path)
    assert line == f'flavour=cpu force_cuda=0 action=compile cache={keyed}'
    legacy.mkdir(parents=True)
    (legacy / 'mmcv-2.1.0-cp311-cp311-linux_x86_64.whl').write_bytes(b'wheel')
    assert dry_run(tmp_path).endswith(f'action=migrate cache={keyed}')
    keyed.mkdir(parents=True)
    (keyed / 'mmcv-2.1.0-cp311-cp311-linux_x86_64.whl').write_bytes(b'wheel')
    assert dry_run(tmp_path).endswith(f'action=reuse cache={keyed}')
    assert sorted(p.name for p in keyed.iterdir()) == ['mmcv-2.1.0-cp311-cp311-linux_x86_64.whl']  # untouched


def test_setup_py_takes_its_requirements_from_the_requirements_folder() -> None:
    import setuptools
    with unittest.mock.patch.object(setuptools, 'setup') as setup:
        runpy.run_path(str(REPO_ROOT / 'setup.py'))
    kwargs = setup.call_args.kwargs

    def lines(name: str) -> list:
        text = (REPO_ROOT / 'requirements' / f'{name}.txt').read_text().splitlines()
        return [line.split('#')[0].strip() for line in text if line.split('#')[0].strip()]

    assert kwargs['install_requires'] == lines('runtime') and 'mmdet3d==1.4.0' in kwargs['install_requires']
    assert kwargs['extras_require']['tests'] == lines('tests')
    assert kwargs['extras_require']['mim'] == ['mmcv==2.1.0']


def test_license_is_apache_2() -> None:
    text = (REPO_ROOT / 'LICENSE').read_text()
    assert 'Apache License' in text and 'Version 2.0, January 2004' in text and '[yyyy]' not in text
