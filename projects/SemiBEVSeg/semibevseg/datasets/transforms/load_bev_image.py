"""Load a camera image and its intrinsics, refusing truncated or non-image files by name."""
from typing import Optional

import mmcv
import numpy as np
from mmcv.transforms import BaseTransform
from mmdet3d.registry import TRANSFORMS
from mmengine.fileio import get

from ...structures import check_intrinsics

_JPEG_START = b'\xff\xd8\xff'
_JPEG_END = b'\xff\xd9'


def check_encoded_image(data: bytes, path: str) -> None:
    """Raise ``ValueError`` naming ``path`` when a JPEG lacks its end-of-image marker.

    OpenCV decodes a truncated JPEG without an error (it fills the missing rows with grey), so a cut
    download would silently become a training image; the EOI marker cannot occur inside scan data
    (JPEG byte stuffing), which makes its absence a reliable sign of truncation.
    """
    if data.startswith(_JPEG_START) and not data.rstrip(b'\x00').endswith(_JPEG_END):
        raise ValueError(f'image file {path} is truncated (no JPEG end-of-image marker)')


@TRANSFORMS.register_module()
class LoadBEVImage(BaseTransform):
    """Read ``results['img_path']`` into ``img`` (H x W x 3 uint8 BGR) and make ``cam2img`` a matrix.

    mmdet3d's ``LoadImageFromFileMono3D`` expects mmdet3d's multi-camera ``images`` dict and decodes
    truncated JPEGs silently; this transform reads the project's flat info items and checks the file.

    Required keys: ``img_path``, ``cam2img``; optional ``img_width`` / ``img_height`` (checked).
    Added keys: ``img``, ``img_shape``, ``ori_shape``; ``cam2img`` becomes a fresh 3 x 3 float64 array.

    Args:
        color_type: ``mmcv.imfrombytes`` flag.
        imdecode_backend: ``mmcv.imfrombytes`` backend.
        backend_args: mmengine file backend arguments.
    """

    def __init__(self,
                 color_type: str = 'color',
                 imdecode_backend: str = 'cv2',
                 backend_args: Optional[dict] = None) -> None:
        self.color_type = color_type
        self.imdecode_backend = imdecode_backend
        self.backend_args = backend_args

    def transform(self, results: dict) -> dict:
        path = results['img_path']
        try:
            data = get(path, backend_args=self.backend_args)
        except FileNotFoundError as error:
            raise FileNotFoundError(f'image file not found: {path}') from error
        check_encoded_image(data, path)
        img = mmcv.imfrombytes(data, flag=self.color_type, backend=self.imdecode_backend)
        if img is None or img.ndim != 3 or img.shape[2] != 3:
            raise ValueError(f'image file {path} is not a readable colour image')
        height, width = img.shape[:2]
        expected = (results.get('img_height', height), results.get('img_width', width))
        if (height, width) != expected:
            raise ValueError(f'image file {path} is {width} x {height} but its info item says '
                             f'{expected[1]} x {expected[0]} (cam2img belongs to that size)')
        cam2img = np.array(results['cam2img'], dtype=np.float64)
        check_intrinsics(cam2img, name=f'cam2img of {path}')
        results['cam2img'] = cam2img[:3, :3].copy()
        results['img'] = img
        results['img_shape'] = (height, width)
        results['ori_shape'] = (height, width)
        return results

    def __repr__(self) -> str:
        return (f'{self.__class__.__name__}(color_type={self.color_type!r}, '
                f'imdecode_backend={self.imdecode_backend!r})')
