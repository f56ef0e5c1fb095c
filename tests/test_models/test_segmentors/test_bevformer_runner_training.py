"""The BEVFormer-VT configs train with the real mmengine Runner on the synthetic world: supervised and semi.

The CPU configs run as they are, except for what keeps this test within about a minute on two shared
cores: a 200 x 150 input, a few iterations on the same two labeled (and two unlabeled) samples, no
workers, no validation and no checkpoints.
"""
import json
from pathlib import Path

from mmengine.runner import Runner

from projects.SemiBEVSeg.semibevseg.engine import load_config
from projects.SemiBEVSeg.semibevseg.experiments.config_derivation import replace_data_roots, set_input_size

REPO_ROOT = Path(__file__).resolve().parents[3]
SUP_CONFIG = 'configs/bevformer/pon_bevformer-vt_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py'
SEMI_CONFIG = 'configs/bevformer/semibevseg_bevformer-vt_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py'
TRAIN_ITERS = 8
INPUT_SIZE = (200, 150)


def datasets_of(dataset_cfg: dict) -> list:
    return list(dataset_cfg['datasets']) if 'datasets' in dataset_cfg else [dataset_cfg]


def small_run_config(config: str, data: dict, work_dir: Path, labeled_ann_file: str, unlabeled_ann_file: str = None):
    cfg = load_config(str(REPO_ROOT / config))
    cfg.work_dir = str(work_dir)
    cfg.train_dataloader.update(num_workers=0, persistent_workers=False)
    ann_files = [labeled_ann_file, unlabeled_ann_file]
    replace_data_roots(cfg.train_dataloader, data['data_root'] + '/')
    set_input_size(cfg.train_dataloader, INPUT_SIZE)
    for dataset, ann_file in zip(datasets_of(cfg.train_dataloader.dataset), ann_files):
        # Two samples per subset = one fixed batch: the loss falls within a few steps.
        dataset.update(ann_file=ann_file, indices=2)
    cfg.train_cfg = dict(type='IterBasedTrainLoop', max_iters=TRAIN_ITERS, val_interval=TRAIN_ITERS + 1)
    for stage in ('val', 'test'):
        cfg[f'{stage}_dataloader'] = cfg[f'{stage}_cfg'] = cfg[f'{stage}_evaluator'] = None
    cfg.default_hooks.checkpoint = None
    cfg.default_hooks.logger.interval = 1
    cfg.log_processor.window_size = 1
    # The visualizer is a named global instance: a second Runner in this process needs its own.
    cfg.visualizer.update(name=f'visualizer_{work_dir.name}', vis_backends=[dict(type='LocalVisBackend')])
    return cfg


def train_and_read_losses(cfg) -> tuple:
    runner = Runner.from_cfg(cfg)
    runner.train()
    scalars = Path(runner.log_dir) / 'vis_data' / 'scalars.json'
    records = [json.loads(line) for line in scalars.read_text().splitlines() if line.strip()]
    return runner, [record for record in records if 'loss' in record]


def assert_loss_falls(losses: list) -> None:
    assert len(losses) == TRAIN_ITERS
    first, last = sum(losses[:3]) / 3, sum(losses[-3:]) / 3
    assert last < first - 0.005, f'loss did not fall: first {first:.4f}, last {last:.4f} ({losses})'


def test_supervised_bevformer_config_loss_falls(converted_synthetic: dict, tmp_path: Path) -> None:
    cfg = small_run_config(SUP_CONFIG, converted_synthetic, tmp_path, converted_synthetic['labeled_info'])
    runner, records = train_and_read_losses(cfg)
    assert type(runner.model.view_transformer).__name__ == 'BEVFormerViewTransformer'
    assert_loss_falls([record['loss'] for record in records])


def test_semi_supervised_bevformer_config_loss_falls(converted_synthetic: dict, tmp_path: Path) -> None:
    cfg = small_run_config(SEMI_CONFIG, converted_synthetic, tmp_path, converted_synthetic['labeled_info'],
                           converted_synthetic['unlabeled_info'])
    runner, records = train_and_read_losses(cfg)
    for branch in (runner.model.student, runner.model.teacher):
        assert type(branch.view_transformer).__name__ == 'BEVFormerViewTransformer'
    # Both consistency terms reach the loss. (The segmentation term starts at exactly 0: the classifier
    # starts at the class priors whatever the input; the VT is not flip-equivariant, so its feature term
    # does not.)
    assert all(record['loss_feature_consistency'] > 0 for record in records)
    assert records[-1]['loss_seg_consistency'] > 0
    assert_loss_falls([record['loss'] for record in records])
