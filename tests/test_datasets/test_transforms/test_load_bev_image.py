"""LoadBEVImage: image + K as a fresh float64 matrix; truncated, non-image and mis-sized files are named."""
import cv2
import numpy as np
import pytest

from projects.SemiBEVSeg.semibevseg.datasets.transforms import LoadBEVImage

K = [[630.0, 0.0, 400.0], [0.0, 620.0, 230.0], [0.0, 0.0, 1.0]]


def write_jpeg(path, width: int = 64, height: int = 48) -> bytes:
    image = np.random.default_rng(0).integers(0, 255, (height, width, 3), dtype=np.uint8)
    cv2.imwrite(str(path), image)
    return path.read_bytes()


def test_loads_bgr_image_and_copies_k(tmp_path) -> None:
    write_jpeg(tmp_path / 'a.jpg')
    results = LoadBEVImage()(dict(img_path=str(tmp_path / 'a.jpg'), cam2img=K, img_width=64, img_height=48))
    assert results['img'].shape == (48, 64, 3) and results['img'].dtype == np.uint8
    assert results['img_shape'] == results['ori_shape'] == (48, 64)
    assert isinstance(results['cam2img'], np.ndarray) and results['cam2img'].dtype == np.float64
    results['cam2img'][0, 0] = 1.0
    assert K[0][0] == 630.0  # the info's K is never modified through the sample


def test_truncated_jpeg_is_refused_by_name(tmp_path) -> None:
    data = write_jpeg(tmp_path / 'cut.jpg')
    (tmp_path / 'cut.jpg').write_bytes(data[:len(data) // 2])
    # OpenCV alone would decode this silently (grey rows), which is why the loader checks the file.
    assert cv2.imread(str(tmp_path / 'cut.jpg')) is not None
    with pytest.raises(ValueError, match=r'cut\.jpg is truncated'):
        LoadBEVImage()(dict(img_path=str(tmp_path / 'cut.jpg'), cam2img=K))


def test_non_image_and_missing_files_are_named(tmp_path) -> None:
    (tmp_path / 'text.jpg').write_text('not an image')
    with pytest.raises(ValueError, match=r'text\.jpg is not a readable colour image'):
        LoadBEVImage()(dict(img_path=str(tmp_path / 'text.jpg'), cam2img=K))
    with pytest.raises(FileNotFoundError, match=r'missing\.jpg'):
        LoadBEVImage()(dict(img_path=str(tmp_path / 'missing.jpg'), cam2img=K))


def test_image_of_another_size_than_its_k_is_refused(tmp_path) -> None:
    write_jpeg(tmp_path / 'small.jpg')
    with pytest.raises(ValueError, match=r'small\.jpg is 64 x 48 but its info item says 1600 x 900'):
        LoadBEVImage()(dict(img_path=str(tmp_path / 'small.jpg'), cam2img=K, img_width=1600, img_height=900))
