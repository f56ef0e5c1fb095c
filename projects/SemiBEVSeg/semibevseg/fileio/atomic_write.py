"""Write a file so that its path holds either the previous file or the complete new one, never a half file.

Every writer of the project goes through :func:`open_atomic` (a stream) or one of the ``write_*_atomic``
functions built on it (bytes, text, JSON, an encoded image, a matplotlib figure): checkpoints
(:class:`~..engine.AtomicLocalBackend`), BEV label PNGs and info files (the converter), the synthetic world,
panels, plots, reports and the tools' ``--out`` files. The content goes to a temporary file in the target's
directory (same file system), which then replaces the target with one ``os.replace``; any failure, a
``KeyboardInterrupt`` included, removes the temporary file. A full disk (``ENOSPC`` / ``EDQUOT``) raises
:class:`DiskFullError`, naming the path, the bytes needed and the bytes free; the previous file is untouched.
Only a killed process leaves a temporary file behind: its name matches :data:`TEMPORARY_NAME`.
"""
import contextlib
import errno
import io
import json
import os
import os.path as osp
import re
import shutil
import tempfile
from typing import Any, Iterator, Optional, Sequence

import numpy as np

DISK_FULL_ERRNOS = (errno.ENOSPC, errno.EDQUOT)
TEMPORARY_SUFFIX = '.tmp'
# ``<target name>.<8 characters of tempfile.mkstemp>.tmp``: what a killed writer leaves next to the target.
TEMPORARY_NAME = re.compile(r'\.[a-z0-9_]{8}' + re.escape(TEMPORARY_SUFFIX) + '$')


class DiskFullError(OSError):
    """No space (or quota) left while writing a file.

    Attributes:
        path: The file that was being written (it still holds its previous content, if any).
        needed: Bytes the complete file needs (a lower bound when ``needed_is_lower_bound``).
        free: Bytes free on the file system of ``path`` when the write failed (None if unknown).
        needed_is_lower_bound: The writer streamed its content, so only the bytes it had produced when the
            disk filled are known.
    """

    def __init__(self,
                 path: str,
                 needed: int,
                 free: Optional[int],
                 code: int = errno.ENOSPC,
                 needed_is_lower_bound: bool = False) -> None:
        super().__init__(code, os.strerror(code), path)
        self.path, self.needed, self.free = path, needed, free
        self.needed_is_lower_bound = needed_is_lower_bound

    def __str__(self) -> str:
        free = 'unknown' if self.free is None else f'{self.free:,} bytes'
        at_least = 'at least ' if self.needed_is_lower_bound else ''
        return (f'{os.strerror(self.errno)} writing {self.path}: it needs {at_least}{self.needed:,} bytes, free '
                f'space on {osp.dirname(self.path) or "."} is {free}; free at least {self.needed:,} bytes and run '
                f'again (the previous content of {osp.basename(self.path)}, if any, is intact)')


def free_bytes(directory: str) -> Optional[int]:
    """Free bytes on the file system of ``directory`` (None when it cannot be asked)."""
    try:
        return shutil.disk_usage(directory).free
    except OSError:
        return None


class _DescriptorStream(io.RawIOBase):
    """A write-only binary stream that hands every byte to ``os.write`` (short writes are retried).

    It has no ``fileno``, so encoders (pickle, PIL, matplotlib) write through :meth:`write`, which counts the
    bytes for :class:`DiskFullError`.
    """

    def __init__(self, fd: int) -> None:
        super().__init__()
        self._fd = fd
        self.requested = 0

    def writable(self) -> bool:
        return True

    def write(self, data: Any) -> int:
        view = memoryview(data).cast('B')
        size = len(view)
        self.requested += size
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        return size


@contextlib.contextmanager
def open_atomic(path: str, durable: bool = False, size: Optional[int] = None) -> Iterator[io.RawIOBase]:
    """A binary stream whose content replaces ``path`` when the ``with`` block ends without an exception.

    Args:
        path: Target file; its directory is created if missing.
        durable: ``fsync`` the file before the rename and the directory after it, so the new file survives a
            power loss too (checkpoints); without it a crash of the machine may lose the newest file, but a
            killed process never leaves a half one.
        size: The complete content's size when known, for the message of a full disk.

    Raises:
        DiskFullError: The file system is full (or the quota reached); the temporary file is removed and
            ``path`` keeps its previous content.
        OSError: Any other write error, likewise without a half file at ``path``; an exception of the
            ``with`` block propagates unchanged, and ``path`` is not touched either.
    """
    directory = osp.dirname(osp.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp_path = tempfile.mkstemp(prefix=osp.basename(path) + '.', suffix=TEMPORARY_SUFFIX, dir=directory)
    stream = _DescriptorStream(fd)
    try:
        try:
            yield stream
            if durable:
                os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp_path, path)
    except BaseException as error:
        if osp.exists(tmp_path):
            os.remove(tmp_path)
        if isinstance(error, OSError) and not isinstance(error, DiskFullError) and error.errno in DISK_FULL_ERRNOS:
            needed = stream.requested if size is None else size
            raise DiskFullError(
                path, needed, free_bytes(directory), error.errno, needed_is_lower_bound=size is None) from error
        raise
    if durable and hasattr(os, 'O_DIRECTORY'):
        directory_fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(directory_fd)
        finally:
            os.close(directory_fd)


def write_bytes_atomic(path: str, data: bytes, durable: bool = False) -> None:
    """Write ``data`` to ``path`` through :func:`open_atomic` (same arguments and errors)."""
    with open_atomic(path, durable=durable, size=len(data)) as stream:
        stream.write(data)


def write_text_atomic(path: str, text: str, durable: bool = False) -> None:
    """:func:`write_bytes_atomic` of ``text`` encoded as UTF-8."""
    write_bytes_atomic(path, text.encode('utf-8'), durable=durable)


def write_json_atomic(path: str, content: Any, indent: Optional[int] = None, durable: bool = False) -> None:
    """:func:`write_text_atomic` of ``content`` as JSON (key order as built) and a newline."""
    write_text_atomic(path, json.dumps(content, indent=indent, sort_keys=False) + '\n', durable=durable)


def print_json_report(document: Any, out: Optional[str] = None) -> None:
    """Print ``document`` as indented JSON (a measuring tool's one output) and, with ``out``, write it there too
    (:func:`write_json_atomic`, the same text)."""
    print(json.dumps(document, indent=2))
    if out:
        write_json_atomic(out, document, indent=2)


def write_image_atomic(path: str, image: np.ndarray, rgb: bool = False, params: Sequence[int] = ()) -> None:
    """Encode ``image`` with OpenCV in the format of ``path``'s extension (PNG without one) and write it.

    Args:
        path: Target file; ``.png``, ``.jpg``, ... select the encoder.
        image: ``H x W`` or ``H x W x 3`` array in OpenCV's channel order (BGR), or RGB with ``rgb=True``.
        rgb: The channels of ``image`` are RGB (as drawn by the visualization), not BGR.
        params: ``cv2.imencode`` parameters, e.g. ``[cv2.IMWRITE_PNG_COMPRESSION, 6]``.

    Raises:
        OSError: OpenCV cannot encode ``image`` in that format (nothing is written), or the write failed as
            in :func:`open_atomic`.
    """
    import cv2
    extension = osp.splitext(path)[1] or '.png'
    pixels = np.ascontiguousarray(image[..., ::-1] if rgb else image)
    try:
        ok, encoded = cv2.imencode(extension, pixels, list(params))
    except cv2.error as error:
        raise OSError(f'could not encode {path}: {error}') from error
    if not ok:
        raise OSError(f'could not encode {path}')
    write_bytes_atomic(path, encoded.tobytes())


def write_figure_atomic(path: str, figure: Any) -> None:
    """Render a matplotlib ``Figure`` with the Agg backend and write it as a PNG (as :func:`open_atomic`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    with open_atomic(path) as stream:
        FigureCanvasAgg(figure).print_png(stream)
