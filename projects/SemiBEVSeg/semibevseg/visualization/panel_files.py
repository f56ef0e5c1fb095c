"""Writing panels to disk: a folder proven writable up front, and image files that are never half written."""
import os
import os.path as osp
import uuid

import cv2
import numpy as np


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
    """Write an ``H x W x 3`` RGB uint8 image so that ``path`` is either absent or complete."""
    tmp = f'{path}.{uuid.uuid4().hex}.tmp'
    ext = osp.splitext(path)[1] or '.png'
    ok, encoded = cv2.imencode(ext, np.ascontiguousarray(rgb[..., ::-1]))
    if not ok:
        raise OSError(f'could not encode {path}')
    try:
        with open(tmp, 'wb') as handle:
            handle.write(encoded.tobytes())
        os.replace(tmp, path)
    finally:
        if osp.exists(tmp):
            os.remove(tmp)
