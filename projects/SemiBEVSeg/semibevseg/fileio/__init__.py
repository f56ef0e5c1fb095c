from .atomic_write import (DISK_FULL_ERRNOS, TEMPORARY_SUFFIX, DiskFullError, free_bytes, write_bytes_atomic,
                           write_text_atomic)

__all__ = ['DISK_FULL_ERRNOS', 'TEMPORARY_SUFFIX', 'DiskFullError', 'free_bytes', 'write_bytes_atomic',
           'write_text_atomic']
