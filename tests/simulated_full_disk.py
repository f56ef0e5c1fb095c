"""A simulated small disk for ENOSPC tests: writes below one directory fail once a byte budget is spent.

``os.write`` is patched so that a write to a file under ``directory`` that would exceed ``capacity`` bytes
writes what still fits (as a real full file system does) and then raises ``OSError(ENOSPC)``;
``shutil.disk_usage`` reports the remaining budget for that directory. Writes elsewhere are untouched.
"""
import errno
import os
import shutil
from typing import Any, Callable


class SimulatedFullDisk:
    """Install with :meth:`install` (a pytest ``monkeypatch``); ``used`` counts the bytes written so far."""

    def __init__(self, directory: str, capacity: int) -> None:
        self.directory = os.path.realpath(directory)
        self.capacity = capacity
        self.used = 0
        self.failures = 0

    def _inside(self, fd: int) -> bool:
        try:
            target = os.readlink(f'/proc/self/fd/{fd}')
        except OSError:
            return False
        return target.startswith(self.directory + os.sep)

    def install(self, monkeypatch: Any) -> 'SimulatedFullDisk':
        real_write: Callable = os.write
        real_disk_usage: Callable = shutil.disk_usage

        def write(fd: int, data: Any) -> int:
            if not self._inside(fd):
                return real_write(fd, data)
            room = self.capacity - self.used
            if len(data) > room:
                if room > 0:
                    self.used += real_write(fd, bytes(data[:room]))
                self.failures += 1
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            written = real_write(fd, data)
            self.used += written
            return written

        def disk_usage(path: Any) -> Any:
            usage = real_disk_usage(path)
            if os.path.realpath(path).startswith(self.directory):
                return type(usage)(self.capacity, self.used, max(0, self.capacity - self.used))
            return usage

        monkeypatch.setattr(os, 'write', write)
        monkeypatch.setattr(shutil, 'disk_usage', disk_usage)
        return self
