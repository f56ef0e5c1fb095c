"""A writer killed by SIGKILL after writing its temporary file, before the rename: what a killed run leaves."""
import subprocess
import sys
from pathlib import Path

ATOMIC_WRITE_SOURCE = Path(__file__).resolve().parents[1] / 'projects' / 'SemiBEVSeg' / 'semibevseg' / 'fileio' / \
    'atomic_write.py'
# Loads atomic_write.py on its own: importing the package would register every model, seconds for nothing.
KILLED_WRITER = r'''
import importlib.util, os, signal, sys
spec = importlib.util.spec_from_file_location('atomic_write', sys.argv[1])
atomic_write = importlib.util.module_from_spec(spec)
spec.loader.exec_module(atomic_write)
os.replace = lambda source, target: os.kill(os.getpid(), signal.SIGKILL)
atomic_write.write_bytes_atomic(sys.argv[2], b'new content')
'''


def kill_during_write(path: Path) -> None:
    """Run ``fileio.write_bytes_atomic(path, b'new content')`` in a process killed just before its rename."""
    result = subprocess.run(
        [sys.executable, '-c', KILLED_WRITER, str(ATOMIC_WRITE_SOURCE),
         str(path)], capture_output=True, timeout=60)
    assert result.returncode == -9, result.stderr
