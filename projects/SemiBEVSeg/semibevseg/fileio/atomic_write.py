"""Write a file so that its path holds either the previous file or the complete new one, never a half file.

Every writer of the project that must survive a kill or a full disk goes through :func:`write_bytes_atomic`:
checkpoints (:class:`~..engine.AtomicLocalBackend`), BEV label PNGs and info files (the converter). The
bytes go to a temporary file in the target's directory (same file system), which then replaces the target
with one ``os.replace``. A full disk (``ENOSPC`` / ``EDQUOT``) removes the temporary file and raises
:class:`DiskFullError`, naming the path, the bytes needed and the bytes free; the previous file is untouched.
"""
import errno
import os
import os.path as osp
import shutil
import tempfile
from typing import Optional

DISK_FULL_ERRNOS = (errno.ENOSPC, errno.EDQUOT)
TEMPORARY_SUFFIX = '.tmp'


class DiskFullError(OSError):
    """No space (or quota) left while writing a file.

    Attributes:
        path: The file that was being written (it still holds its previous content, if any).
        needed: Bytes the complete file needs.
        free: Bytes free on the file system of ``path`` when the write failed (None if unknown).
    """

    def __init__(self, path: str, needed: int, free: Optional[int], code: int = errno.ENOSPC) -> None:
        super().__init__(code, os.strerror(code), path)
        self.path, self.needed, self.free = path, needed, free

    def __str__(self) -> str:
        free = 'unknown' if self.free is None else f'{self.free:,} bytes'
        return (f'{os.strerror(self.errno)} writing {self.path}: it needs {self.needed:,} bytes, free space on '
                f'{osp.dirname(self.path) or "."} is {free}; free at least {self.needed:,} bytes and run again '
                f'(the previous content of {osp.basename(self.path)}, if any, is intact)')


def free_bytes(directory: str) -> Optional[int]:
    """Free bytes on the file system of ``directory`` (None when it cannot be asked)."""
    try:
        return shutil.disk_usage(directory).free
    except OSError:
        return None


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        written = os.write(fd, view)
        view = view[written:]


def write_bytes_atomic(path: str, data: bytes, durable: bool = False) -> None:
    """Write ``data`` to ``path`` via a temporary file and ``os.replace``.

    Args:
        path: Target file; its directory is created if missing.
        data: The complete content.
        durable: ``fsync`` the file before the rename and the directory after it, so the new file survives a
            power loss too (checkpoints); without it a crash of the machine may lose the newest file, but a
            killed process never leaves a half one.

    Raises:
        DiskFullError: The file system is full (or the quota reached); the temporary file is removed and
            ``path`` keeps its previous content.
        OSError: Any other write error, likewise without a half file at ``path``.
    """
    directory = osp.dirname(osp.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp_path = tempfile.mkstemp(prefix=osp.basename(path) + '.', suffix=TEMPORARY_SUFFIX, dir=directory)
    try:
        try:
            _write_all(fd, data)
            if durable:
                os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp_path, path)
    except BaseException as error:
        if osp.exists(tmp_path):
            os.remove(tmp_path)
        if isinstance(error, OSError) and error.errno in DISK_FULL_ERRNOS:
            raise DiskFullError(path, len(data), free_bytes(directory), error.errno) from error
        raise
    if durable and hasattr(os, 'O_DIRECTORY'):
        directory_fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(directory_fd)
        finally:
            os.close(directory_fd)


def write_text_atomic(path: str, text: str, durable: bool = False) -> None:
    """:func:`write_bytes_atomic` of ``text`` encoded as UTF-8."""
    write_bytes_atomic(path, text.encode('utf-8'), durable=durable)
