"""Reading and atomically writing the project's JSON info files and label-directory stamps."""
import json
import os.path as osp
from typing import Any, Dict

from .. import fileio

LABEL_STAMP_NAME = 'label_protocol.json'


def write_text_atomic(path: str, text: str) -> None:
    """Write ``text`` so that ``path`` is either absent, the old file, or complete.

    The text goes to a temporary file in the same directory, which then replaces ``path`` in one
    ``os.replace`` (atomic on POSIX and Windows within one file system); a full disk raises
    :class:`~...fileio.DiskFullError` naming the path and the bytes needed (see :mod:`...fileio.atomic_write`).
    """
    fileio.write_text_atomic(path, text)


def write_json_atomic(path: str, content: Any, indent: int = None) -> None:
    """Write ``content`` as JSON (and a newline) atomically, as :func:`write_text_atomic`."""
    write_text_atomic(path, json.dumps(content, indent=indent, sort_keys=False) + '\n')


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
