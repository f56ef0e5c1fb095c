"""LoadBEVLabel: decodes the 15-bit label; refuses wrong size, dtype, channels and bit depth by name;
passes unlabeled samples through without opening anything."""
import cv2
import numpy as np
import pytest

from projects.SemiBEVSeg.semibevseg.datasets.transforms import LoadBEVLabel
from projects.SemiBEVSeg.semibevseg.structures import BEVGrid, decode_bev_label, encode_bev_label


def random_label() -> np.ndarray:
    rng = np.random.default_rng(1)
    return encode_bev_label(rng.random((14, ) + BEVGrid().shape) < 0.3, rng.random(BEVGrid().shape) < 0.2)


def test_decodes_classes_and_validity(tmp_path) -> None:
    packed = random_label()
    cv2.imwrite(str(tmp_path / 'l.png'), packed)
    results = LoadBEVLabel()(dict(label_path=str(tmp_path / 'l.png'), is_labeled=True))
    labels, valid = decode_bev_label(packed)
    assert results['gt_bev_seg'].shape == (14, 196, 200) and results['gt_bev_seg'].dtype == bool
    np.testing.assert_array_equal(results['gt_bev_seg'], labels)
    np.testing.assert_array_equal(results['gt_bev_valid'], valid)


def test_unlabeled_sample_opens_nothing() -> None:
    results = LoadBEVLabel()(dict(label_path='/nonexistent/label.png', is_labeled=False))
    assert 'gt_bev_seg' not in results


@pytest.mark.parametrize('name, image, message', [
    ('eight_bit.png', np.zeros((196, 200), np.uint8), 'has dtype uint8, expected a 16-bit'),
    ('small.png', np.zeros((98, 100), np.uint16), r'has shape \(98, 100\), expected \(196, 200\)'),
    ('colour.png', np.zeros((196, 200, 3), np.uint16), r'has shape \(196, 200, 3\)'),
    ('bit15.png', np.full((196, 200), 1 << 15, np.uint16), 'uses bits above bit 14'),
])
def test_malformed_labels_are_named(tmp_path, name: str, image: np.ndarray, message: str) -> None:
    cv2.imwrite(str(tmp_path / name), image)
    with pytest.raises(ValueError, match=f'{name} {message}'):
        LoadBEVLabel()(dict(label_path=str(tmp_path / name), is_labeled=True))


def test_missing_and_undecodable_labels_are_named(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match=r'gone\.png'):
        LoadBEVLabel()(dict(label_path=str(tmp_path / 'gone.png'), is_labeled=True))
    (tmp_path / 'junk.png').write_bytes(b'\x89PNG not really')
    with pytest.raises(ValueError, match=r'junk\.png is not a readable PNG'):
        LoadBEVLabel()(dict(label_path=str(tmp_path / 'junk.png'), is_labeled=True))
