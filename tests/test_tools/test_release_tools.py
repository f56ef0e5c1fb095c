"""The tools mmdet3d users know: slurm_test.sh, print_config.py, publish_model.py, --sync-bn, analyze_logs --keys."""
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from mmengine.config import Config

from projects.SemiBEVSeg.semibevseg.experiments.training_curves import load_scalars, train_time_summary

REPO_ROOT = Path(__file__).resolve().parents[2]
for folder in ('misc', 'model_converters', 'analysis_tools'):
    sys.path.insert(0, str(REPO_ROOT / 'tools' / folder))
import analyze_logs  # noqa: E402
import print_config  # noqa: E402
import publish_model  # noqa: E402

SEMI_CPU_CONFIG = str(REPO_ROOT / 'configs' / 'semibevseg' /
                      'semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')
SUP_CPU_CONFIG = str(REPO_ROOT / 'configs' / 'pon' / 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py')


# ------------------------------------------------------------------------------------------- slurm_test.sh
def test_slurm_test_runs_test_py_under_srun_with_the_slurm_launcher(tmp_path: Path) -> None:
    fake_bin = tmp_path / 'bin'
    fake_bin.mkdir()
    (fake_bin / 'srun').write_text('#!/bin/sh\nfor a in "$@"; do echo "$a"; done > "$SRUN_LOG"\n')
    (fake_bin / 'srun').chmod(0o755)
    checkpoint = tmp_path / 'iter_10.pth'
    checkpoint.write_bytes(b'x')
    env = dict(os.environ, PATH=f'{fake_bin}:{os.environ["PATH"]}', SRUN_LOG=str(tmp_path / 'srun.log'), GPUS='4')
    subprocess.run(
        ['bash', 'tools/slurm_test.sh', 'gpu', 'eval', 'CONFIG.py',
         str(checkpoint), '--out-metrics', 'm.json'],
        cwd=REPO_ROOT,
        env=env,
        check=True,
        timeout=60)
    args = (tmp_path / 'srun.log').read_text().split('\n')
    assert args[:3] == ['-p', 'gpu', '--job-name=eval'] and '--gres=gpu:4' in args and '--ntasks=4' in args
    tail = args[args.index(str(REPO_ROOT / 'tools' / 'test.py')):]
    assert tail[:6] == [
        str(REPO_ROOT / 'tools' / 'test.py'), 'CONFIG.py',
        str(checkpoint), '--launcher=slurm', '--out-metrics', 'm.json'
    ]


def test_slurm_test_names_a_missing_checkpoint(tmp_path: Path) -> None:
    result = subprocess.run(['bash', 'tools/slurm_test.sh', 'gpu', 'eval', 'CONFIG.py',
                             str(tmp_path / 'no.pth')],
                            cwd=REPO_ROOT,
                            capture_output=True,
                            text=True,
                            timeout=60)
    assert result.returncode != 0 and f'checkpoint not found: {tmp_path / "no.pth"}' in result.stderr


# ------------------------------------------------------------------------------------------ print_config.py
def test_print_config_resolves_inheritance_and_options_and_saves_a_loadable_file(tmp_path: Path, capsys) -> None:
    saved = tmp_path / 'full.py'
    text = print_config.main([SEMI_CPU_CONFIG, '--cfg-options', 'train_cfg.max_iters=7', '--save-path', str(saved)])
    assert 'GroupNormResNet' in text and 'ConjointRotation' in text  # from the _base_ files
    assert 'Config:' in capsys.readouterr().out
    cfg = Config.fromfile(str(saved))
    assert cfg.train_cfg.max_iters == 7 and cfg.model.segmentor.backbone.depth == 18


def test_print_config_refuses_an_unknown_option_key() -> None:
    with pytest.raises(SystemExit, match='trian_cfg'):
        print_config.main([SEMI_CPU_CONFIG, '--cfg-options', 'trian_cfg.max_iters=7'])


# ----------------------------------------------------------------------------------------- publish_model.py
@pytest.fixture(scope='module')
def semi_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A Runner-style checkpoint of the CPU Semi-BEVseg model whose teacher differs from its student."""
    from mmdet3d.registry import MODELS
    from mmengine.registry import init_default_scope

    from projects.SemiBEVSeg.semibevseg.engine import load_config
    cfg = load_config(SEMI_CPU_CONFIG)
    init_default_scope(cfg.default_scope)
    torch.manual_seed(0)
    model = MODELS.build(cfg.model)
    with torch.no_grad():
        for parameter in model.teacher.parameters():
            parameter.add_(0.5)
    optimizer = torch.optim.Adam(model.student.parameters(), lr=1e-3)
    path = tmp_path_factory.mktemp('semi') / 'iter_20.pth'
    torch.save(
        dict(
            state_dict=model.state_dict(),
            optimizer=optimizer.state_dict(),
            meta=dict(
                iter=20,
                cfg='semi config text',
                hook_msgs=dict(last_ckpt='x'),
                dataset_meta=dict(classes=('drivable_area', ))),
            message_hub=dict(),
            param_schedulers=[]), path)
    return path


def test_publish_extracts_the_teacher_as_a_bev_segmentor_that_the_sup_only_config_loads(
        semi_checkpoint: Path, tmp_path: Path) -> None:
    from mmdet3d.registry import MODELS
    from mmengine.registry import init_default_scope

    from projects.SemiBEVSeg.semibevseg.engine import load_config
    final = Path(publish_model.main([str(semi_checkpoint), str(tmp_path / 'release' / 'semibevseg_r18.pth')]))
    digest = hashlib.sha256(final.read_bytes()).hexdigest()
    assert final.name == f'semibevseg_r18-{digest[:8]}.pth'
    assert sorted(p.name for p in final.parent.iterdir()) == [final.name]  # no temporary file left

    release = torch.load(final, map_location='cpu')  # weights only: loads under torch's safe default
    assert sorted(release) == ['meta', 'state_dict']  # no optimizer, message hub or schedulers
    assert release['meta']['published_network'] == 'teacher' and 'hook_msgs' not in release['meta']
    assert 'cfg' not in release['meta'] and release['meta']['iter'] == 20
    assert not any(key.startswith(('teacher.', 'student.')) for key in release['state_dict'])

    cfg = load_config(SUP_CPU_CONFIG)
    init_default_scope(cfg.default_scope)
    segmentor = MODELS.build(cfg.model)
    assert type(segmentor).__name__ == 'BEVSegmentor'
    segmentor.load_state_dict(release['state_dict'], strict=True)
    semi = torch.load(semi_checkpoint, map_location='cpu', weights_only=False)['state_dict']
    for key, value in segmentor.state_dict().items():
        assert torch.equal(value, semi[f'teacher.{key}']), key
    key = next(name for name, _ in segmentor.named_parameters())
    assert not torch.equal(semi[f'teacher.{key}'], semi[f'student.{key}'])  # so the check above tells them apart


def test_publish_can_keep_both_networks_or_take_the_student(semi_checkpoint: Path, tmp_path: Path) -> None:
    both = torch.load(publish_model.publish(str(semi_checkpoint), str(tmp_path / 'both.pth'), 'none'))
    assert any(k.startswith('teacher.') for k in both['state_dict']) and 'cfg' in both['meta']
    student = torch.load(publish_model.publish(str(semi_checkpoint), str(tmp_path / 's.pth'), 'student'))
    semi = torch.load(semi_checkpoint, map_location='cpu', weights_only=False)['state_dict']
    key = next(iter(student['state_dict']))
    assert torch.equal(student['state_dict'][key], semi[f'student.{key}'])


def test_publish_refuses_bad_input_and_writes_nothing(semi_checkpoint: Path, tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match='checkpoint not found'):
        publish_model.main([str(tmp_path / 'missing.pth'), str(tmp_path / 'out.pth')])
    with pytest.raises(SystemExit, match="no 'network_1.' entries"):
        publish_model.main([str(semi_checkpoint), str(tmp_path / 'out.pth'), '--extract', 'network_1'])
    with pytest.raises(SystemExit, match='must end with .pth'):
        publish_model.main([str(semi_checkpoint), str(tmp_path / 'out.ckpt')])
    assert list(tmp_path.iterdir()) == []


def test_a_single_network_checkpoint_is_only_stripped(tmp_path: Path) -> None:
    source = tmp_path / 'sup.pth'
    torch.save(dict(state_dict={'head.w': torch.ones(2)}, optimizer=dict(state={}), meta=dict(iter=3)), source)
    release = torch.load(publish_model.publish(str(source), str(tmp_path / 'out' / 'sup.pth')))
    assert list(release['state_dict']) == ['head.w'] and 'published_network' not in release['meta']


# ------------------------------------------------------------------------------------------------ --sync-bn
def test_sync_bn_is_set_for_distributed_gpu_runs_only(capsys) -> None:
    from projects.SemiBEVSeg.semibevseg.engine.sync_bn import apply_sync_bn
    cfg = Config(dict())
    assert apply_sync_bn(cfg, 'torch', 'pytorch', cuda_available=True) == 'torch' and cfg.sync_bn == 'torch'
    single = Config(dict())
    assert apply_sync_bn(single, 'torch', 'none', cuda_available=True) is None and 'sync_bn' not in single
    assert 'nothing to synchronise' in capsys.readouterr().err
    with pytest.raises(ValueError, match='SyncBatchNorm needs CUDA'):
        apply_sync_bn(Config(dict()), 'mmcv', 'slurm', cuda_available=False)
    assert apply_sync_bn(Config(dict()), 'none', 'pytorch', cuda_available=True) is None


def test_train_py_offers_sync_bn() -> None:
    result = subprocess.run([sys.executable, 'tools/train.py', '--help'],
                            cwd=REPO_ROOT,
                            capture_output=True,
                            text=True,
                            timeout=300)
    assert result.returncode == 0 and '--sync-bn {none,torch,mmcv}' in result.stdout


# ----------------------------------------------------------------------------------- analyze_logs --keys
def _work_dir(root: Path, times: list) -> Path:
    vis = root / '20260101_000000' / 'vis_data'
    vis.mkdir(parents=True)
    lines = [dict(iter=10 * (i + 1), loss=1.0 - 0.1 * i, lr=1e-3, time=t, data_time=0.1) for i, t in enumerate(times)]
    lines.append(dict(mIoU=0.25, step=10 * len(times)))
    (vis / 'scalars.json').write_text('\n'.join(json.dumps(line) for line in lines) + '\n')
    return root


def test_keys_plots_the_requested_series_and_names_unknown_keys(tmp_path: Path, capsys) -> None:
    work_dir = _work_dir(tmp_path / 'run', [5.0, 1.0, 1.2, 0.8])
    out = tmp_path / 'keys.png'
    analyze_logs.main([str(work_dir), '--keys', 'loss', 'mIoU', '--out', str(out)])
    assert out.stat().st_size > 0 and 'run: loss, run: mIoU' in capsys.readouterr().out
    with pytest.raises(SystemExit, match=r"no run logged \['los'\]; logged keys: \['data_time', 'loss'"):
        analyze_logs.main([str(work_dir), '--keys', 'los', '--out', str(tmp_path / 'x.png')])
    assert not (tmp_path / 'x.png').exists()


def test_summary_reports_time_per_iteration_without_the_start_up_window(tmp_path: Path, capsys) -> None:
    summary = train_time_summary(load_scalars(str(_work_dir(tmp_path / 'run', [5.0, 1.0, 1.2, 0.8])))[0])
    assert summary['last_iter'] == 40 and summary['mean_s_per_iter'] == pytest.approx(1.0)
    assert summary['slowest_iter'] == 30 and summary['fastest_iter'] == 40
    assert summary['estimated_hours'] == pytest.approx(40 / 3600)
    analyze_logs.main([str(tmp_path / 'run'), '--summary'])
    assert 'run: 40 iterations, 1.000 s/iter' in capsys.readouterr().out
