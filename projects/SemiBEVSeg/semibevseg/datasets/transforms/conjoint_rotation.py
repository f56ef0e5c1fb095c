"""Conjoint rotation: yaw the camera virtually, warping the image and rotating the BEV label with it."""
import math
from typing import Optional, Tuple

import cv2
import numpy as np
from mmcv.transforms import BaseTransform
from mmcv.transforms.utils import cache_randomness
from mmdet3d.registry import TRANSFORMS

from ...structures import BEVGrid, check_intrinsics, homography_to_cv2, rotate_bev_label, yaw_homography

BORDER_MODES = {'replicate': cv2.BORDER_REPLICATE, 'zero': cv2.BORDER_CONSTANT, 'reflect': cv2.BORDER_REFLECT}


def warp_image_by_yaw(img: np.ndarray,
                      cam2img: np.ndarray,
                      alpha: float,
                      border_mode: str = 'replicate') -> Tuple[np.ndarray, np.ndarray]:
    """Image seen by the camera yawed by ``alpha`` about its own y axis (same K).

    Args:
        img: ``H x W x C`` image.
        cam2img: 3 x 3 intrinsics of ``img``.
        alpha: Yaw in radians (:func:`yaw_rotation` convention).
        border_mode: ``'replicate'``, ``'zero'`` or ``'reflect'`` for pixels that come from outside.

    Returns:
        ``(warped, H1)``: the ``H x W x C`` warped image and the 3 x 3 homography ``K R K^-1`` that maps
        continuous original pixels to continuous rotated pixels.
    """
    homography = yaw_homography(cam2img, alpha)
    height, width = img.shape[:2]
    warped = cv2.warpPerspective(
        img,
        homography_to_cv2(homography), (width, height),
        flags=cv2.INTER_LINEAR,
        borderMode=BORDER_MODES[border_mode],
        borderValue=0)
    if warped.ndim < img.ndim:  # cv2 drops a trailing channel axis of size 1
        warped = warped[..., None]
    return warped, homography


def rescale_homography(homography: np.ndarray, from_shape: Tuple[int, int], to_shape: Tuple[int, int]) -> np.ndarray:
    """A pixel homography of a ``from_shape`` image expressed in the pixels of the same image resized.

    A resize scales continuous pixels by ``S = diag(W' / W, H' / H, 1)`` (and ``K`` to ``S K``), so
    ``K R K^-1`` of the original image becomes ``S H S^-1``: e.g. ``conjoint_rotation_homography`` recorded
    on the 1600 x 900 image, in the pixels of the resized network input.

    Args:
        homography: 3 x 3 homography in continuous pixels of the ``from_shape`` image.
        from_shape: ``(H, W)`` of that image (``conjoint_rotation_img_shape``).
        to_shape: ``(H', W')`` of the resized image (``img_shape`` after ``Resize3D``).

    Returns:
        The 3 x 3 homography in continuous pixels of the ``to_shape`` image.
    """
    scale = np.diag([to_shape[1] / from_shape[1], to_shape[0] / from_shape[0], 1.0])
    return scale @ homography @ np.linalg.inv(scale)


@TRANSFORMS.register_module()
class ConjointRotation(BaseTransform):
    """Virtually yaw the camera: image by ``H1 = K R K^-1``, BEV label and validity by ``R``.

    With probability ``prob`` an angle ``alpha ~ U(-alpha_max, alpha_max)`` is drawn; the image is warped
    (bilinear) and, for labeled samples, ``gt_bev_seg`` / ``gt_bev_valid`` are rotated about the camera
    origin (nearest). ``cam2img`` is unchanged: the virtual camera has the same intrinsics. Unlabeled
    samples (no ``gt_bev_seg``) get the image warp only. A sample that is not drawn is returned untouched
    (no warp, no copy). Either way the results record ``conjoint_rotation_angle`` (radians, 0 when not
    drawn), ``conjoint_rotation_homography`` (3 x 3 ``H1`` in continuous pixels, identity when not drawn)
    and ``conjoint_rotation_img_shape`` (``(H, W)`` of the image warped), so the geometry travels as a
    matrix, not a flag. ``H1`` maps pixels of the image this transform received to pixels of the image it
    returns, both of ``conjoint_rotation_img_shape``: before ``Resize3D`` (the configs' order) that is the
    full-resolution image, not the network input; :func:`rescale_homography` gives ``H1`` in the pixels
    of the resized image.

    Required keys: ``img``, ``cam2img``; optional ``gt_bev_seg`` (``C x Z x X`` bool) with
    ``gt_bev_valid`` (``Z x X`` bool). Modified keys: ``img``, ``gt_bev_seg``, ``gt_bev_valid``. Added keys:
    ``conjoint_rotation_angle``, ``conjoint_rotation_homography``, ``conjoint_rotation_img_shape``.

    Args:
        alpha_max: Largest yaw in degrees (paper: 35).
        prob: Probability of rotating a sample (paper: 0.5).
        border_mode: Image border for pixels from outside the original view: ``'replicate'`` (default),
            ``'zero'`` or ``'reflect'``.
        bev_grid: Grid of the BEV label (:class:`BEVGrid` keyword arguments).
    """

    def __init__(self,
                 alpha_max: float = 35.0,
                 prob: float = 0.5,
                 border_mode: str = 'replicate',
                 bev_grid: dict = dict()) -> None:
        if not 0.0 <= prob <= 1.0:
            raise ValueError(f'ConjointRotation prob must lie in [0, 1], got {prob}')
        if not 0.0 <= alpha_max < 90.0:
            raise ValueError(f'ConjointRotation alpha_max must lie in [0, 90) degrees, got {alpha_max}')
        if border_mode not in BORDER_MODES:
            raise ValueError(f'ConjointRotation border_mode must be one of {sorted(BORDER_MODES)}, '
                             f'got {border_mode!r}')
        self.alpha_max = alpha_max
        self.prob = prob
        self.border_mode = border_mode
        self.bev_grid = BEVGrid(**bev_grid)

    @cache_randomness
    def _sample_angle(self) -> Optional[float]:
        """A yaw in radians, or ``None`` when this sample is not rotated."""
        if np.random.rand() >= self.prob:
            return None
        return math.radians(np.random.uniform(-self.alpha_max, self.alpha_max))

    def transform(self, results: dict) -> dict:
        """Rotate one sample (see the class docstring)."""
        alpha = self._sample_angle()
        results['conjoint_rotation_img_shape'] = tuple(results['img'].shape[:2])
        if alpha is None:
            results['conjoint_rotation_angle'] = 0.0
            results['conjoint_rotation_homography'] = np.eye(3)
            return results
        check_intrinsics(results['cam2img'], name=f"cam2img of {results.get('img_path', 'a sample')}")
        results['img'], homography = warp_image_by_yaw(results['img'], results['cam2img'], alpha, self.border_mode)
        if 'gt_bev_seg' in results:
            labels, valid = results['gt_bev_seg'], results.get('gt_bev_valid')
            if valid is None or labels.shape[1:] != self.bev_grid.shape or valid.shape != self.bev_grid.shape:
                raise ValueError(f"ConjointRotation expects gt_bev_seg C x {self.bev_grid.shape} and gt_bev_valid "
                                 f"{self.bev_grid.shape} for {results.get('img_path', 'a sample')}, got "
                                 f"{labels.shape} and {None if valid is None else valid.shape}")
            results['gt_bev_seg'], results['gt_bev_valid'] = rotate_bev_label(labels, valid, alpha, self.bev_grid)
        elif results.get('is_labeled', False):
            raise KeyError(f"ConjointRotation got a labeled sample without gt_bev_seg "
                           f"({results.get('img_path', 'unknown image')}): load the BEV label before it")
        results['conjoint_rotation_angle'] = alpha
        results['conjoint_rotation_homography'] = homography
        return results

    def __repr__(self) -> str:
        return (f'{self.__class__.__name__}(alpha_max={self.alpha_max}, prob={self.prob}, '
                f'border_mode={self.border_mode!r}, bev_grid={self.bev_grid.to_dict()})')
