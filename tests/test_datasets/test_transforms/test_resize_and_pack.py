"""mmdet3d's Resize3D (reused) scales K per axis exactly as scale_intrinsics; PackBEVSegInputs follows
the pipeline contract of docs/architecture.md."""
import numpy as np
import pytest
import torch
from mmdet3d.datasets.transforms import Resize3D

from projects.SemiBEVSeg.semibevseg.datasets.transforms import PackBEVSegInputs
from projects.SemiBEVSeg.semibevseg.structures import scale_intrinsics

K = np.array([[1266.4, 0.0, 816.3], [0.0, 1266.4, 491.5], [0.0, 0.0, 1.0]])


def nuscenes_sized_results() -> dict:
    img = np.zeros((900, 1600, 3), dtype=np.uint8)
    img[:, 800:] = 255  # right half white: the resize must keep it on the right
    return dict(img=img, img_shape=(900, 1600), ori_shape=(900, 1600), cam2img=K.copy(), img_path='x.jpg')


def test_resize_to_800x600_scales_k_rows_by_their_own_axis() -> None:
    results = Resize3D(scale=(800, 600), keep_ratio=False)(nuscenes_sized_results())
    assert results['img'].shape == (600, 800, 3)
    assert results['img_shape'] == (600, 800)
    np.testing.assert_allclose(results['cam2img'], scale_intrinsics(K, 0.5, 600 / 900), rtol=0, atol=1e-12)
    assert results['img'][:, 401:, 0].min() == 255 and results['img'][:, :399, 0].max() == 0


def test_pack_labeled_sample() -> None:
    results = nuscenes_sized_results()
    results.update(
        is_labeled=True,
        sample_data_token='tok',
        scene_name='scene-0001',
        keyframe_index=3,
        gt_bev_seg=np.zeros((14, 196, 200), bool),
        gt_bev_valid=np.ones((196, 200), bool))
    results['gt_bev_seg'][4, 10, 20] = True
    packed = PackBEVSegInputs()(results)
    img = packed['inputs']['img']
    assert img.dtype == torch.uint8 and tuple(img.shape) == (3, 900, 1600)
    assert torch.equal(img[0], torch.from_numpy(results['img'][:, :, 0]))
    sample = packed['data_samples']
    assert sample.metainfo['cam2img'] == K.tolist()
    assert sample.metainfo['keyframe_index'] == 3 and sample.metainfo['is_labeled'] is True
    assert tuple(sample.gt_bev_seg.label.shape) == (14, 196, 200)
    assert tuple(sample.gt_bev_seg.valid.shape) == (1, 196, 200)
    assert sample.gt_bev_seg.label[4, 10, 20] and sample.gt_bev_seg.label.sum() == 1


def test_pack_unlabeled_sample_has_no_label_and_labeled_without_label_fails() -> None:
    results = nuscenes_sized_results()
    results['is_labeled'] = False
    assert 'gt_bev_seg' not in PackBEVSegInputs()(results)['data_samples']
    results['is_labeled'] = True
    with pytest.raises(KeyError, match='put LoadBEVLabel before PackBEVSegInputs'):
        PackBEVSegInputs()(results)
