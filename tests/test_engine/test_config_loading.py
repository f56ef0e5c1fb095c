"""Bad config paths and mistyped --cfg-options keys fail with messages that name them."""
import os
import subprocess
import sys

import pytest

from projects.SemiBEVSeg.semibevseg.engine import load_config

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
RUNTIME = os.path.join(REPO_ROOT, 'configs', '_base_', 'default_runtime.py')


def test_missing_config_names_the_path() -> None:
    with pytest.raises(FileNotFoundError, match='configs/does_not_exist.py'):
        load_config('configs/does_not_exist.py')


def test_unknown_top_level_cfg_option_names_the_key() -> None:
    with pytest.raises(KeyError, match='trian_dataloader'):
        load_config(RUNTIME, {'trian_dataloader.batch_size': 2})


def test_runner_setting_the_config_leaves_at_its_default_is_accepted() -> None:
    cfg = load_config(RUNTIME, {'compile': True})
    assert 'compile' not in load_config(RUNTIME) and cfg.compile is True


def test_known_cfg_option_is_merged() -> None:
    cfg = load_config(RUNTIME, {'default_hooks.logger.interval': 7})
    assert cfg.default_hooks.logger.interval == 7


@pytest.mark.parametrize('tool', ['train.py', 'test.py'])
def test_tools_report_missing_config(tool: str) -> None:
    args = [sys.executable, os.path.join(REPO_ROOT, 'tools', tool), 'configs/nope.py']
    if tool == 'test.py':
        args.append('nope.pth')
    result = subprocess.run(args, capture_output=True, text=True, cwd=REPO_ROOT)
    assert result.returncode != 0
    assert "config file not found: 'configs/nope.py'" in result.stderr


def test_dataloader_and_sampler_batch_sizes_must_agree() -> None:
    semi_config = os.path.join(REPO_ROOT, 'configs', 'semibevseg',
                               'semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py')
    cfg = load_config(semi_config)
    assert cfg.train_dataloader.batch_size == cfg.train_dataloader.sampler.batch_size
    with pytest.raises(ValueError, match=r'train_dataloader.batch_size=6 but train_dataloader.sampler.batch_size=8'):
        load_config(semi_config, {'train_dataloader.batch_size': 6})


def test_cfg_option_no_module_accepts_is_named_when_built() -> None:
    from mmdet3d.registry import MODELS
    from mmengine.registry import init_default_scope
    cpu_config = os.path.join(REPO_ROOT, 'configs', 'pon', 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py')
    cfg = load_config(cpu_config, {'model.view_transformer.depth_bins': 7})
    init_default_scope('mmdet3d')
    with pytest.raises(TypeError, match='depth_bins'):
        MODELS.build(cfg.model)
