"""The CPU config trains with the real Runner (tools/train.py) and tools/test.py evaluates its checkpoint."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[3]
CPU_CONFIG = 'configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py'
TRAIN_ITERS = 40


def data_options(converted: dict) -> list:
    root = converted['data_root'].rstrip('/') + '/'
    options = []
    for loader in ('train_dataloader', 'val_dataloader', 'test_dataloader'):
        # One process, no workers: the 2-core test machine is shared.
        options += [
            f'{loader}.dataset.data_root={root}', f'{loader}.num_workers=0', f'{loader}.persistent_workers=False'
        ]
    return options


def run_tool(args: list, tmp_path: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, OMP_NUM_THREADS='1', MKL_NUM_THREADS='1')
    result = subprocess.run([sys.executable, *args],
                            cwd=REPO_ROOT,
                            env=env,
                            capture_output=True,
                            text=True,
                            timeout=1200)
    (tmp_path / f'{Path(args[0]).stem}.log').write_text(result.stdout + result.stderr)
    assert result.returncode == 0, (result.stdout + result.stderr)[-4000:]
    return result


def logged_losses(work_dir: Path) -> list:
    scalars = sorted(work_dir.glob('*/vis_data/scalars.json'))
    assert scalars, f'no scalars.json under {work_dir}'
    records = [json.loads(line) for line in scalars[-1].read_text().splitlines() if line.strip()]
    return [record['loss'] for record in records if 'loss' in record]


def test_cpu_config_loss_falls_and_test_tool_prints_the_iou_table(converted_synthetic: dict, tmp_path: Path) -> None:
    work_dir = tmp_path / 'work'
    train_options = data_options(converted_synthetic) + [
        f'train_cfg.max_iters={TRAIN_ITERS}', f'train_cfg.val_interval={TRAIN_ITERS}',
        f'default_hooks.checkpoint.interval={TRAIN_ITERS}', 'default_hooks.logger.interval=1',
        'log_processor.window_size=1'
    ]
    trained = run_tool(['tools/train.py', CPU_CONFIG, '--work-dir',
                        str(work_dir), '--cfg-options', *train_options], tmp_path)
    # The CPU config trains in bfloat16 where the CPU has it, float32 otherwise, and the log says which.
    precision_lines = [
        line for line in (trained.stdout + trained.stderr).splitlines()
        if 'MixedPrecisionOptimWrapper: training in' in line
    ]
    assert len(precision_lines) == 1 and ('bfloat16' in precision_lines[0] or 'float32' in precision_lines[0])

    losses = logged_losses(work_dir)
    assert len(losses) == TRAIN_ITERS
    # Soft Dice over 14 classes, most absent from a small world, moves in a narrow band: compare the first
    # and last quarter and require a downward trend over the whole run.
    quarter = TRAIN_ITERS // 4
    first, last = float(np.mean(losses[:quarter])), float(np.mean(losses[-quarter:]))
    slope = float(np.polyfit(np.arange(TRAIN_ITERS), losses, 1)[0])
    assert last < first - 0.005 and slope < 0, f'loss did not fall: {first:.4f} -> {last:.4f}, slope {slope:.2e}'

    checkpoint = work_dir / f'iter_{TRAIN_ITERS}.pth'
    assert checkpoint.is_file()
    metrics_file = tmp_path / 'metrics.json'
    result = run_tool([
        'tools/test.py', CPU_CONFIG,
        str(checkpoint), '--work-dir',
        str(tmp_path / 'test'), '--out-metrics',
        str(metrics_file), '--cfg-options', *data_options(converted_synthetic)
    ], tmp_path)
    output = result.stdout + result.stderr
    assert 'BEV segmentation IoU (%)' in output
    for class_name in ('drivable_area', 'walkway', 'car', 'pedestrian', 'barrier', 'mIoU'):
        assert any(line.split()[:1] == [class_name] for line in output.splitlines()), class_name
    metrics = json.loads(metrics_file.read_text())
    assert 0.0 <= metrics['mIoU'] <= 1.0 and 'IoU_drivable_area' in metrics
