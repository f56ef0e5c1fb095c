"""Writing panels to disk: a folder proven writable up front, and image files that are never half written."""
import os
import os.path as osp
import uuid

import numpy as np

from .. import fileio


def ensure_writable_dir(path: str, what: str) -> None:
    """Create ``path`` if needed and prove a file can be written there (the probe is removed).

    Raises:
        OSError: naming ``what`` and ``path`` when it is not a writable folder.
    """
    probe = osp.join(path, f'.write-probe-{uuid.uuid4().hex}')
    try:
        os.makedirs(path, exist_ok=True)
        with open(probe, 'wb'):
            pass
        os.remove(probe)
    except OSError as error:
        raise OSError(f'{what} {path!r} cannot be written: {error.strerror or error}') from error


def write_image_atomic(path: str, rgb: np.ndarray) -> None:
    """Write an ``H x W x 3`` RGB uint8 image so that ``path`` holds its previous content or the whole image.

    RGB is the drawing functions' channel order; the format follows the extension (PNG without one).

    Raises:
        OSError: the image cannot be encoded, or the write failed (see :func:`...fileio.open_atomic`).
    """
    fileio.write_image_atomic(path, rgb, rgb=True)
