"""A minimal 16-bit greyscale PNG encoder for label maps.

``cv2.imencode`` and Pillow take ~0.5 ms per 196 x 200 label (their per-row filter search dominates);
writing the PNG chunks directly with zlib takes ~0.1 ms, a sizeable share of the per-camera cost of
label conversion. Every scan line uses PNG filter type 2 ("Up": the byte difference to the line above),
which turns the mostly row-constant label maps into zeros that deflate quickly and compactly. The output
is a standard PNG, read back by OpenCV and Pillow.
"""
import struct
import zlib

import numpy as np

_SIGNATURE = b'\x89PNG\r\n\x1a\n'


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack('>I', len(data)) + tag + data + struct.pack('>I', zlib.crc32(tag + data) & 0xFFFFFFFF)


def encode_uint16_png(image: np.ndarray, level: int = 1) -> bytes:
    """PNG bytes of an ``H x W`` uint16 image (bit depth 16, greyscale), deterministic for equal input."""
    image = np.asarray(image)
    if image.ndim != 2 or image.dtype != np.uint16:
        raise ValueError(f'expected an H x W uint16 image, got {image.dtype} {image.shape}')
    height, width = image.shape
    data = image.astype('>u2').view(np.uint8).reshape(height, 2 * width)
    scanlines = np.empty((height, 1 + 2 * width), dtype=np.uint8)
    scanlines[:, 0] = 2  # filter type Up; the line above the first one is all zeros
    scanlines[0, 1:] = data[0]
    np.subtract(data[1:], data[:-1], out=scanlines[1:, 1:])  # modulo 256, as PNG specifies
    header = struct.pack('>IIBBBBB', width, height, 16, 0, 0, 0, 0)
    return (_SIGNATURE + _chunk(b'IHDR', header) + _chunk(b'IDAT', zlib.compress(scanlines.tobytes(), level)) +
            _chunk(b'IEND', b''))
