"""An mmengine file backend whose writes are atomic and name a full disk (used for checkpoints)."""
from pathlib import Path
from typing import Union

from mmengine.fileio import LocalBackend, register_backend

from ..fileio import write_bytes_atomic, write_text_atomic

ATOMIC_LOCAL_BACKEND = 'semibevseg_atomic_local'


class AtomicLocalBackend(LocalBackend):
    """:class:`mmengine.fileio.LocalBackend` with ``put`` / ``put_text`` through a temporary file and a rename.

    mmengine writes a checkpoint with ``open(path, 'wb')``, so a kill or a full disk during the write leaves a
    half ``iter_N.pth``. Here the file at a path is always the previous one or the complete new one
    (``fsync``-ed, as a checkpoint is worth the milliseconds), and ``ENOSPC`` raises
    :class:`~..fileio.DiskFullError` naming the path, the bytes needed and the bytes free. Select it with
    ``backend_args=dict(backend='semibevseg_atomic_local')`` (:class:`AtomicCheckpointHook` does by default).
    """

    def put(self, obj: bytes, filepath: Union[str, Path]) -> None:
        """Write ``obj`` to ``filepath`` atomically (and durably)."""
        write_bytes_atomic(str(filepath), obj, durable=True)

    def put_text(self, obj: str, filepath: Union[str, Path], encoding: str = 'utf-8') -> None:
        """Write ``obj`` to ``filepath`` atomically (and durably) in ``encoding``."""
        if encoding.lower().replace('-', '') == 'utf8':
            write_text_atomic(str(filepath), obj, durable=True)
        else:
            write_bytes_atomic(str(filepath), obj.encode(encoding), durable=True)


register_backend(ATOMIC_LOCAL_BACKEND, AtomicLocalBackend, force=True)
