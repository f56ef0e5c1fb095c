"""Reading the project's JSON info files and describing label directories (written with ``fileio``)."""
import json
import os.path as osp
from typing import Any, Dict

LABEL_STAMP_NAME = 'label_protocol.json'


def load_info_file(path: str) -> Dict[str, Any]:
    """Load an info file and check its top-level layout (``metainfo`` dict + ``data_list`` list).

    Raises:
        FileNotFoundError: ``path`` does not exist.
        ValueError: the file is not JSON or lacks ``metainfo`` / ``data_list``; the message names it.
    """
    if not osp.isfile(path):
        raise FileNotFoundError(f'info file not found: {path}')
    try:
        with open(path) as stream:
            info = json.load(stream)
    except json.JSONDecodeError as error:
        raise ValueError(f'info file {path} is not valid JSON: {error}') from error
    if not isinstance(info, dict) or not isinstance(info.get('metainfo'), dict) \
            or not isinstance(info.get('data_list'), list):
        raise ValueError(f'info file {path} must be a JSON object with a "metainfo" object and a '
                         f'"data_list" list (created by tools/create_data.py)')
    return info


def label_stamp(label_protocol: str, bev_grid: dict, classes: tuple) -> Dict[str, Any]:
    """The description written next to converted labels, compared by the dataset against its info file."""
    return dict(label_protocol=label_protocol, bev_grid=dict(bev_grid), classes=list(classes))
