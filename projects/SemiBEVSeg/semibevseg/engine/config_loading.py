"""Config loading for the command-line tools, with errors that name what is wrong."""
import os
from typing import Dict, Optional

from mmengine.config import Config


def load_config(path: str, cfg_options: Optional[Dict] = None) -> Config:
    """Load ``path`` and merge ``--cfg-options`` into it.

    Args:
        path: Config file.
        cfg_options: Parsed ``--cfg-options`` (``{'a.b': value}``).

    Raises:
        FileNotFoundError: ``path`` does not exist (the message names it).
        KeyError: A ``--cfg-options`` key whose top-level entry the config does not have: such a typo
            would otherwise silently add an unused setting. Deeper new keys are passed through; the
            module that receives them rejects unknown arguments by name when it is built.
    """
    if not os.path.isfile(path):
        raise FileNotFoundError(f'config file not found: {path!r} (from {os.getcwd()})')
    cfg = Config.fromfile(path)
    if cfg_options:
        unknown = sorted(key for key in cfg_options if key.split('.')[0] not in cfg)
        if unknown:
            raise KeyError(f'--cfg-options key(s) {unknown} name no top-level entry of {path}; '
                           f'known entries: {sorted(cfg.keys())}')
        cfg.merge_from_dict(cfg_options)
    return cfg
