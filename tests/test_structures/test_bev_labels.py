import numpy as np
import pytest

from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES, INVALID_BIT, decode_bev_label, encode_bev_label


def test_codec_round_trips_every_bit() -> None:
    rng = np.random.default_rng(0)
    labels = rng.random((14, 196, 200)) < 0.3
    invalid = rng.random((196, 200)) < 0.2
    packed = encode_bev_label(labels, invalid)
    assert packed.dtype == np.uint16
    decoded, valid = decode_bev_label(packed)
    np.testing.assert_array_equal(decoded, labels)
    np.testing.assert_array_equal(valid, ~invalid)


def test_bit_layout_follows_pon() -> None:
    labels = np.zeros((14, 2, 2), dtype=bool)
    labels[BEV_CLASSES.index('car'), 0, 0] = True
    labels[BEV_CLASSES.index('drivable_area'), 0, 1] = True
    invalid = np.array([[False, False], [True, False]])
    packed = encode_bev_label(labels, invalid)
    assert packed[0, 0] == 1 << 4 and packed[0, 1] == 1 and packed[1, 0] == 1 << INVALID_BIT


def test_decode_refuses_non_integer_maps() -> None:
    with pytest.raises(ValueError, match='integer'):
        decode_bev_label(np.zeros((4, 4), dtype=np.float32))
