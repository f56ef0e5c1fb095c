"""tools/quickstart.sh (tools/quickstart.py), the main-job command, on its minimal setting: every stage runs,
the report folder holds the per-class IoU of both methods, the training curves, BEV panels and the metrics
JSON, and a repeated run reuses the world and the trained runs."""
import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES

REPO_ROOT = Path(__file__).resolve().parents[2]


def _load_tool():
    spec = importlib.util.spec_from_file_location('semibevseg_quickstart', REPO_ROOT / 'tools' / 'quickstart.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


quickstart = _load_tool()


def run_quickstart(*args: str, timeout: int = 1800) -> subprocess.CompletedProcess:
    env = dict(os.environ, QUICKSTART_PYTHON=sys.executable, OMP_NUM_THREADS='1')
    return subprocess.run(['bash', 'tools/quickstart.sh', *args],
                          cwd=REPO_ROOT,
                          env=env,
                          capture_output=True,
                          text=True,
                          timeout=timeout)


def test_minimal_quickstart_writes_the_report(tmp_path: Path) -> None:
    out_dir, world = tmp_path / 'quickstart', tmp_path / 'world'
    result = run_quickstart('--tiny', '--skip-setup', '--workers', '1', '--out-dir', str(out_dir), '--data-root',
                            str(world))
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-6000:]

    # Progress throughout: the six stage headers in order, training and validation iterations.
    stages = [int(n) for n in re.findall(r'^\[quickstart (\d)/6 \|', result.stdout, re.M)]
    assert stages == [1, 2, 3, 4, 5, 6]
    assert 'Iter(train) [4/4]' in result.stdout and 'Iter(val)' in result.stdout
    assert re.search(r'^\[quickstart\] finished in \d\d:\d\d', result.stdout, re.M)

    report = out_dir / 'report'
    metrics = json.loads((report / 'metrics.json').read_text())
    assert list(metrics['runs']) == ['sup-only', 'semibevseg'] and metrics['baseline'] == 'sup-only'
    for name, run in metrics['runs'].items():
        iou = run['test']['IoU']
        assert list(iou) == list(BEV_CLASSES), name
        assert all(value is None or 0.0 <= value <= 1.0 for value in iou.values()), name
        assert run['test']['mIoU'] is not None and 0.0 <= run['test']['mIoU'] <= 1.0
        assert run['iterations'] == 4
        # The report's numbers are those tools/test.py wrote for the final checkpoint.
        written = json.loads((out_dir / name / 'test_metrics.json').read_text())
        assert abs(written['mIoU'] - run['test']['mIoU']) < 1e-9
    # Validation curves: the supervised model, and the method's teacher and student, every 2 iterations.
    assert [p['iter'] for p in metrics['runs']['sup-only']['validation']['mIoU']['history']] == [2, 4]
    semi_validation = metrics['runs']['semibevseg']['validation']
    assert set(semi_validation) == {'teacher/mIoU', 'student/mIoU'}
    assert [p['iter'] for p in semi_validation['teacher/mIoU']['history']] == [2, 4]
    runs = metrics['runs']
    assert abs(metrics['mIoU_gain'] - (runs['semibevseg']['test']['mIoU'] - runs['sup-only']['test']['mIoU'])) < 1e-9
    # The report says what a user should and should not conclude from one short run.
    assert 'not whether a method beats sup-only' in metrics['conclusion']

    # The side-by-side table is printed and saved.
    table = (report / 'iou_table.txt').read_text()
    header = table.splitlines()[0].split()
    assert header == ['class', 'sup-only', 'semibevseg', 'gain']
    for class_name in BEV_CLASSES + ('mIoU', ):
        assert any(line.split()[:1] == [class_name] for line in table.splitlines()), class_name
    assert table.strip() in result.stdout

    curves = cv2.imread(str(report / 'training_curves.png'))
    assert curves is not None and curves.shape[1] > curves.shape[0] > 200
    assert len(metrics['files']['panels']) == 2
    for panel in metrics['files']['panels']:
        image = cv2.imread(str(report / panel))
        assert image is not None and image.shape[2] == 3
    hook_panels = {Path(p).name for p in metrics['files']['hook_panels']}
    assert {
        'sup-only_val_batch0_0_4.png', 'semibevseg_val_teacher_batch0_0_4.png', 'semibevseg_val_student_batch0_0_4.png'
    } <= hook_panels
    # The configs that were run are kept next to the report, so the runs can be repeated.
    assert (out_dir / 'configs' / 'sup-only.py').is_file() and (out_dir / 'configs' / 'semibevseg.py').is_file()

    # Repeated: the world and both trained runs are reused, and the report shows the same numbers.
    checkpoint_time = (out_dir / 'semibevseg' / 'iter_4.pth').stat().st_mtime_ns
    again = run_quickstart('--tiny', '--skip-setup', '--workers', '1', '--out-dir', str(out_dir), '--data-root',
                           str(world))
    assert again.returncode == 0, (again.stdout + again.stderr)[-6000:]
    assert f'reusing the world in {world} (same settings)' in again.stdout
    for name in ('sup-only', 'semibevseg'):
        assert f'{name} is already trained with this config' in again.stdout
    assert 'Iter(train)' not in again.stdout
    assert (out_dir / 'semibevseg' / 'iter_4.pth').stat().st_mtime_ns == checkpoint_time
    assert (report / 'iou_table.txt').read_text() == table


def test_bad_knobs_fail_before_any_work(tmp_path: Path) -> None:
    for args, message in ((['--iters', 'ten'], "argument --iters: must be a whole number, got 'ten'"),
                          (['--iters', '4', '--val-interval',
                            '5'], '1 <= --val-interval <= --iters'), (['--scenes', '1'], '--scenes must be >= 2'),
                          (['--frobnicate'], 'unrecognized arguments: --frobnicate'),
                          (['--methods', 'sup-only fixmatch'],
                           "unknown method 'fixmatch' in --methods"), (['--methods',
                                                                        'cps cps'], '--methods names a method twice'),
                          (['--methods',
                            ' '], '--methods is empty'), (['--seed',
                                                           '-1'], "argument --seed: must be a whole number, got '-1'")):
        result = run_quickstart(*args, '--skip-setup', '--out-dir', str(tmp_path / 'out'), timeout=60)
        assert result.returncode == 2, args
        assert message in result.stderr, (args, result.stderr)
    assert not (tmp_path / 'out').exists()


def test_tiny_sets_the_defaults_and_explicit_options_win_in_any_order(monkeypatch: pytest.MonkeyPatch) -> None:
    for option in quickstart.WHOLE_NUMBER_OPTIONS.values():
        monkeypatch.delenv(option.variable, raising=False)
    monkeypatch.delenv('QUICKSTART_METHODS', raising=False)
    args = quickstart.parse_args(['--iters', '6', '--tiny'])
    assert (args.iters, args.val_interval, args.scenes, args.samples_per_scene) == (6, 2, 2, 6)
    assert (args.val_samples, args.test_samples, args.panels) == (6, 6, 2)
    assert quickstart.parse_args(['--tiny', '--iters', '6']).iters == 6
    default = quickstart.parse_args([])
    assert (default.iters, default.val_interval, default.scenes, default.methods) == (200, 50, 8,
                                                                                      ['sup-only', 'semibevseg'])


def test_environment_variables_set_the_defaults(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv('QUICKSTART_ITERS', '30')
    monkeypatch.setenv('QUICKSTART_VAL_INTERVAL', '10')
    monkeypatch.setenv('QUICKSTART_METHODS', 'sup-only cps')
    monkeypatch.setenv('QUICKSTART_SKIP_SETUP', '1')
    args = quickstart.parse_args([])
    assert (args.iters, args.val_interval, args.methods, args.skip_setup) == (30, 10, ['sup-only', 'cps'], True)
    assert quickstart.parse_args(['--iters', '40']).iters == 40
    assert quickstart.parse_args(['--tiny']).iters == 4  # --tiny replaces the environment's defaults too


def test_runs_train_in_float32_unless_asked_for_the_configs_precision(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    from mmengine.config import Config

    monkeypatch.delenv('QUICKSTART_PRECISION', raising=False)
    data_root = tmp_path / 'world'
    data_root.mkdir()
    (data_root / 'semibevseg_infos_val.json').write_text(
        json.dumps(dict(metainfo={}, data_list=[dict(sample_data_token=str(i)) for i in range(8)])))
    methods = ['--methods', 'sup-only semibevseg cps']
    for options, expected in (([], 'float32'), (['--precision', 'auto'], 'auto')):
        out_dir = tmp_path / expected
        args = quickstart.parse_args([*methods, *options, '--out-dir', str(out_dir), '--data-root', str(data_root)])
        quickstart.Quickstart(args).write_configs()
        for name in args.methods:
            cfg = Config.fromfile(str(out_dir / 'configs' / f'{name}.py'))
            assert cfg.optim_wrapper.dtype == expected, (name, options)
    monkeypatch.setenv('QUICKSTART_PRECISION', 'auto')
    assert quickstart.parse_args([]).precision == 'auto'
    with pytest.raises(SystemExit):
        quickstart.parse_args(['--precision', 'bfloat16'])


def test_every_method_has_its_cpu_config() -> None:
    for name, method in quickstart.METHODS.items():
        assert (REPO_ROOT / method.config).is_file(), name
