"""Pack a pipeline results dict into the model's ``inputs`` and ``Det3DDataSample``."""
from typing import Sequence

import numpy as np
import torch
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS
from mmdet3d.structures import Det3DDataSample
from mmengine.structures import PixelData

DEFAULT_META_KEYS = ('cam2img', 'img_shape', 'ori_shape', 'img_path', 'sample_data_token', 'scene_name',
                     'keyframe_index', 'is_labeled', 'camera')


@TRANSFORMS.register_module()
class PackBEVSegInputs(BaseTransform):
    """``results`` -> ``{'inputs': {'img': 3 x H x W uint8}, 'data_samples': Det3DDataSample}``.

    The data sample's metainfo holds ``meta_keys`` (``cam2img`` as a 3 x 3 list, the K of the image as
    it is now); labeled samples also carry ``gt_bev_seg = PixelData(label=C x Z x X bool,
    valid=1 x Z x X bool)``.

    Args:
        meta_keys: Keys copied into the metainfo when present in ``results``.
    """

    def __init__(self, meta_keys: Sequence[str] = DEFAULT_META_KEYS) -> None:
        self.meta_keys = tuple(meta_keys)

    def transform(self, results: dict) -> dict:
        img = results['img']
        if img.ndim != 3 or img.dtype != np.uint8:
            raise ValueError(f'PackBEVSegInputs expects an H x W x 3 uint8 image, got {img.dtype} {img.shape} '
                             f'for {results.get("img_path")}')
        img_tensor = torch.from_numpy(np.ascontiguousarray(img.transpose(2, 0, 1)))
        metainfo = {}
        for key in self.meta_keys:
            if key in results:
                value = results[key]
                metainfo[key] = value.tolist() if key == 'cam2img' else value
        data_sample = Det3DDataSample(metainfo=metainfo)
        if results.get('is_labeled', False):
            if 'gt_bev_seg' not in results:
                raise KeyError(f'labeled sample {results.get("img_path")} has no gt_bev_seg: put LoadBEVLabel '
                               f'before PackBEVSegInputs in the pipeline')
            labels = torch.from_numpy(np.ascontiguousarray(results['gt_bev_seg'], dtype=bool))
            valid = torch.from_numpy(np.ascontiguousarray(results['gt_bev_valid'], dtype=bool))[None]
            data_sample.gt_bev_seg = PixelData(label=labels, valid=valid)
        return dict(inputs=dict(img=img_tensor), data_samples=data_sample)

    def __repr__(self) -> str:
        return f'{self.__class__.__name__}(meta_keys={self.meta_keys})'
