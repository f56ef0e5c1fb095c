"""benchmarks/quickstart_iteration_times.py: float32 against the default precision, end to end through train.py."""
import json
import os.path as osp
import sys

import pytest
from mmengine.config import Config, DictAction

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
sys.path.insert(0, osp.join(REPO_ROOT, 'benchmarks'))
import quickstart_iteration_times as benchmark  # noqa: E402

SUP_CONFIG, SEMI_CONFIG = benchmark.QUICKSTART_CONFIGS


def _config_with(config_path: str, options: list) -> Config:
    import argparse
    namespace = argparse.Namespace()
    DictAction(option_strings=[], dest='options')(None, namespace, options)
    config = Config.fromfile(osp.join(REPO_ROOT, config_path))
    config.merge_from_dict(namespace.options)
    return config


def _training_datasets(dataset: dict) -> list:
    if 'datasets' in dataset:
        return [leaf for child in dataset['datasets'] for leaf in _training_datasets(child)]
    return _training_datasets(dataset['dataset']) if 'dataset' in dataset else [dataset]


@pytest.mark.parametrize('config_path, model_key', [(SUP_CONFIG, None), (SEMI_CONFIG, 'segmentor')])
def test_float32_runs_switch_off_autocast_and_channels_last_and_move_every_training_dataset(
        config_path: str, model_key: str) -> None:
    config = _config_with(config_path, benchmark.run_options(config_path, 'float32', 40, 'data/elsewhere/'))
    model = config.model[model_key] if model_key else config.model
    assert config.optim_wrapper.dtype == 'float32' and model.channels_last is False
    datasets = _training_datasets(config.train_dataloader.dataset)
    assert len(datasets) == (2 if model_key else 1)  # the semi config: labeled + unlabeled
    assert all(dataset.data_root == 'data/elsewhere/' for dataset in datasets)
    assert config.val_dataloader.dataset.data_root == 'data/elsewhere/'  # the runner builds it even unused
    assert config.train_cfg.max_iters == 40 and config.train_cfg.val_begin > 40  # no validation, not at the end


def test_default_runs_keep_the_configs_precision() -> None:
    default = Config.fromfile(osp.join(REPO_ROOT, SUP_CONFIG))
    config = _config_with(SUP_CONFIG, benchmark.run_options(SUP_CONFIG, 'default', 40))
    assert config.optim_wrapper == default.optim_wrapper and config.model == default.model
    assert config.train_dataloader == default.train_dataloader


def test_window_times_are_the_training_windows_after_the_warm_up(tmp_path) -> None:
    """Not validation rows, nor the short window mmengine logs where a pass over the data ends (iteration 27)."""
    rows = [
        dict(iter=10, time=1.5, loss=1.0),
        dict(iter=20, time=0.8, loss=0.9),
        dict(iter=27, time=0.9, loss=0.8),
        dict(iter=30, time=0.7, loss=0.8),
        dict(iter=30, mIoU=10.0, step=30),
        dict(iter=40, time=0.6, loss=0.7)
    ]
    path = tmp_path / 'scalars.json'
    path.write_text(''.join(json.dumps(row) + '\n' for row in rows))
    assert benchmark.window_times(str(path), skip=20) == [0.7, 0.6]
    assert benchmark.summarise([
        dict(precision='float32', window_times=[1.0, 1.2]),
        dict(precision='default', window_times=[0.5, 0.6]),
        dict(precision='default', window_times=[0.5, 0.6]),
        dict(precision='float32', window_times=[1.0, 0.8])
    ]) == dict(
        seconds_per_iter_float32=1.0, seconds_per_iter_default=0.55, speedup=1.818)


@pytest.mark.parametrize('argv, message', [(['--iters', '35'], 'multiple of the log window'),
                                           (['--iters', '20', '--skip', '20'], 'multiple of the log window'),
                                           (['--configs', 'configs/none.py'], 'no config file configs/none.py'),
                                           (['--data-root', 'data/no-such-world/'], 'no directory data/no-such')])
def test_bad_arguments_are_named(argv: list, message: str, capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit):
        benchmark.parse_args(argv)
    assert message in capsys.readouterr().err


def test_a_real_run_reports_its_logged_windows_and_precision(converted_synthetic: dict) -> None:
    """One short default-precision run of the sup-only quickstart config on the test world, through train.py."""
    args = benchmark.parse_args(['--iters', '10', '--skip', '0', '--data-root', converted_synthetic['data_root']])
    run = benchmark.time_run(SUP_CONFIG, 'default', args)
    assert run['precision'] == 'default' and len(run['window_times']) == 1 and run['window_times'][0] > 0
    assert run['log_precision'].startswith('MixedPrecisionOptimWrapper: training in')
