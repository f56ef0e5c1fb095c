"""Children of the CPU configs sized for subprocess tests: the tiny converted world, 200 x 150 input, no
workers, a checkpoint every iteration, no validation during training.

They reuse the config derivation of the quickstart and the protocol (data roots, input size, test subset) but
keep the config's schedule apart from ``max_iters``: the resume tests need the EMA ramp and the learning rate
of the real config, which shortening the schedule would rescale.
"""
import os
from typing import Optional

from mmengine.config import Config

from projects.SemiBEVSeg.semibevseg.experiments.config_derivation import (evenly_spaced_subset, replace_data_roots,
                                                                          set_input_size)

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
SEMI_CPU_CONFIG = os.path.join(REPO_ROOT, 'configs', 'semibevseg',
                               'semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')
SUP_CPU_CONFIG = os.path.join(REPO_ROOT, 'configs', 'pon', 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py')
TEST_INPUT_SIZE = (200, 150)


def _write_run_config(path: str, base: str, converted: dict, max_iters: int, train_ann_files: list,
                      num_test_samples: Optional[int]) -> str:
    cfg = Config.fromfile(base)
    for loader in ('val', 'test') if num_test_samples is None else ('val', ):
        cfg[f'{loader}_dataloader'] = cfg[f'{loader}_evaluator'] = cfg[f'{loader}_cfg'] = None
    loaders = [cfg[loader] for loader in ('train_dataloader', 'test_dataloader') if cfg.get(loader)]
    for loader in loaders:
        replace_data_roots(loader, converted['data_root'] + '/')
        set_input_size(loader, TEST_INPUT_SIZE)
        loader.update(num_workers=0, persistent_workers=False)
    train_datasets = cfg.train_dataloader.dataset.get('datasets', [cfg.train_dataloader.dataset])
    for dataset, ann_file in zip(train_datasets, train_ann_files, strict=True):
        dataset.ann_file = os.path.basename(ann_file)
    if num_test_samples is not None:
        cfg.test_dataloader.batch_size = 1
        evenly_spaced_subset(cfg.test_dataloader.dataset, num_test_samples)
    cfg.train_cfg.update(max_iters=max_iters, val_interval=max_iters)
    cfg.default_hooks.logger.interval = 1
    cfg.default_hooks.checkpoint.update(interval=1, save_best=None)
    cfg.visualizer.vis_backends = [dict(type='LocalVisBackend')]
    cfg.dump(path)
    return path


def write_semi_run_config(path: str, converted: dict, max_iters: int, num_val_samples: int = 5) -> str:
    """Write the child of the semi-supervised CPU config to ``path`` and return it.

    Args:
        path: Config file to write.
        converted: The ``converted_synthetic`` fixture.
        max_iters: Training iterations.
        num_val_samples: Test images (odd, so two ranks need a padded sample).
    """
    return _write_run_config(path, SEMI_CPU_CONFIG, converted, max_iters,
                             [converted['labeled_info'], converted['unlabeled_info']], num_val_samples)


def write_sup_run_config(path: str, converted: dict, max_iters: int) -> str:
    """Write the child of the sup-only CPU config (labeled subset, no evaluation) to ``path`` and return it.

    Args:
        path: Config file to write.
        converted: The ``converted_synthetic`` fixture.
        max_iters: Training iterations.
    """
    return _write_run_config(path, SUP_CPU_CONFIG, converted, max_iters, [converted['labeled_info']], None)
