"""Config loading for the command-line tools, with errors that name what is wrong."""
import inspect
import os
from typing import Dict, FrozenSet, Optional

from mmengine.config import Config


def load_config(path: str, cfg_options: Optional[Dict] = None) -> Config:
    """Load ``path`` and merge ``--cfg-options`` into it.

    Args:
        path: Config file.
        cfg_options: Parsed ``--cfg-options`` (``{'a.b': value}``).

    Raises:
        FileNotFoundError: ``path`` does not exist (the message names it).
        ValueError: A dataloader whose ``batch_size`` and its sampler's ``batch_size`` disagree (see
            :func:`check_batch_sizes`).
        KeyError: A ``--cfg-options`` key whose top-level entry neither the config has nor the Runner
            reads (:func:`runner_config_keys`, e.g. ``compile``): such a typo would otherwise silently add
            an unused setting. Deeper new keys are passed through; the module that receives them rejects
            unknown arguments by name when it is built.
    """
    if not os.path.isfile(path):
        raise FileNotFoundError(f'config file not found: {path!r} (from {os.getcwd()})')
    cfg = Config.fromfile(path)
    if cfg_options:
        known = set(cfg.keys()) | runner_config_keys()
        unknown = sorted(key for key in cfg_options if key.split('.')[0] not in known)
        if unknown:
            raise KeyError(f'--cfg-options key(s) {unknown} name no top-level entry of {path}; '
                           f'known entries: {sorted(cfg.keys())}')
        cfg.merge_from_dict(cfg_options)
    check_batch_sizes(cfg, path)
    return cfg


def runner_config_keys() -> FrozenSet[str]:
    """Top-level config keys that ``Runner.from_cfg`` reads, present in a config or not.

    ``--cfg-options compile=True`` (or ``randomness.seed=1`` on a config without ``randomness``) is a
    Runner setting a config may leave at its default, not a typo.
    """
    from mmengine.runner import Runner
    keys = set(inspect.signature(Runner.__init__).parameters) - {'self', 'cfg'}
    # Read by the Runner from the config itself rather than passed as arguments (mmengine 0.10).
    return frozenset(
        keys | {
            'custom_imports', 'model_wrapper_cfg', 'find_unused_parameters', 'sync_bn', 'compile',
            'activation_checkpointing', 'efficient_conv_bn_eval'
        })


def check_batch_sizes(cfg: Config, path: str) -> None:
    """Refuse a dataloader whose batch size differs from its batch-forming sampler's.

    ``mmdet.MultiSourceSampler`` lays out indices so that every ``batch_size`` consecutive ones hold the
    labeled / unlabeled ratio; a DataLoader cutting batches of another size silently breaks that ratio.
    """
    for name in ('train_dataloader', 'val_dataloader', 'test_dataloader'):
        loader = cfg.get(name)
        if not isinstance(loader, dict) or not isinstance(loader.get('sampler'), dict):
            continue
        loader_batch, sampler_batch = loader.get('batch_size'), loader['sampler'].get('batch_size')
        if sampler_batch is not None and loader_batch != sampler_batch:
            raise ValueError(f'{path}: {name}.batch_size={loader_batch} but {name}.sampler.batch_size='
                             f'{sampler_batch}; they must be equal (set both through one batch_size variable)')
