"""The label PNG encoder writes standard 16-bit PNGs that OpenCV and Pillow read back exactly."""
import io

import cv2
import numpy as np
import pytest
from PIL import Image

from projects.SemiBEVSeg.semibevseg.datasets.converters import encode_uint16_png


@pytest.mark.parametrize('image', [
    np.random.default_rng(0).integers(0, 2**16, (196, 200)).astype(np.uint16),
    np.zeros((196, 200), np.uint16),
    np.tile(np.arange(200, dtype=np.uint16) * 300, (3, 1)),
])
def test_round_trip_through_opencv_and_pillow(image: np.ndarray) -> None:
    data = encode_uint16_png(image)
    decoded = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    assert decoded.dtype == np.uint16
    np.testing.assert_array_equal(decoded, image)
    np.testing.assert_array_equal(np.asarray(Image.open(io.BytesIO(data))), image)
    assert encode_uint16_png(image.copy()) == data  # deterministic


def test_refuses_other_dtypes() -> None:
    with pytest.raises(ValueError, match='uint16'):
        encode_uint16_png(np.zeros((4, 4), np.uint8))
