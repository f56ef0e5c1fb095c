from .atomic_write import (DISK_FULL_ERRNOS, TEMPORARY_NAME, TEMPORARY_SUFFIX, DiskFullError, free_bytes, open_atomic,
                           print_json_report, write_bytes_atomic, write_figure_atomic, write_image_atomic,
                           write_json_atomic, write_text_atomic)

__all__ = [
    'DISK_FULL_ERRNOS', 'TEMPORARY_NAME', 'TEMPORARY_SUFFIX', 'DiskFullError', 'free_bytes', 'open_atomic',
    'print_json_report', 'write_bytes_atomic', 'write_figure_atomic', 'write_image_atomic', 'write_json_atomic',
    'write_text_atomic'
]
