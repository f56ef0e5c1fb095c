"""Random colour jitter of normalised image tensors, a geometry-free consistency perturbation."""
import math
from typing import Sequence, Tuple

import torch
from mmdet3d.registry import MODELS

from .base_perturbation import BasePerturbation

# Luma weights of RGB (ITU-R BT.601) and the RGB <-> YIQ matrices used for the hue rotation.
_LUMA_RGB = (0.299, 0.587, 0.114)
_RGB_TO_YIQ = ((0.299, 0.587, 0.114), (0.596, -0.274, -0.322), (0.211, -0.523, 0.312))


@MODELS.register_module()
class ColourJitterPerturbation(BasePerturbation):
    """Per-image brightness, contrast, saturation and hue jitter; K and the BEV frame are unchanged.

    The batch arrives normalised by the data preprocessor, so the jitter undoes the normalisation with
    ``mean`` / ``std`` (which must be the preprocessor's, in its channel order), jitters pixel values in
    [0, 255] and normalises again. It runs inside the model because the teacher and the student need two
    views of one loaded image (mmdet's ``MultiBranch`` pipeline breaks with mmdet3d's dict inputs).
    Factors are drawn per image: brightness ``b ~ U(1 - brightness, 1 + brightness)`` scales the pixels,
    contrast ``c`` scales them about the image's mean luma, saturation ``s`` about each pixel's luma, and
    hue rotates the chroma plane of YIQ by ``h * 2 pi`` with ``h ~ U(-hue, hue)`` (a linear stand-in for
    an HSV hue shift that leaves grey pixels unchanged; torchvision is not in the stack).

    Args:
        brightness: Brightness jitter strength (0 disables).
        contrast: Contrast jitter strength.
        saturation: Saturation jitter strength.
        hue: Hue jitter as a fraction of a full turn, at most 0.5.
        mean: Per-channel mean of the data preprocessor.
        std: Per-channel std of the data preprocessor.
        channel_order: ``'rgb'`` (preprocessor with ``bgr_to_rgb=True``) or ``'bgr'``.
    """

    def __init__(self,
                 brightness: float = 0.4,
                 contrast: float = 0.4,
                 saturation: float = 0.4,
                 hue: float = 0.1,
                 mean: Sequence[float] = (123.675, 116.28, 103.53),
                 std: Sequence[float] = (58.395, 57.12, 57.375),
                 channel_order: str = 'rgb') -> None:
        super().__init__()
        for name, value, high in (('brightness', brightness, 1.0), ('contrast', contrast, 1.0),
                                  ('saturation', saturation, 1.0), ('hue', hue, 0.5)):
            if not 0.0 <= value <= high:
                raise ValueError(f'ColourJitterPerturbation.{name} must lie in [0, {high}], got {value}')
        if channel_order not in ('rgb', 'bgr'):
            raise ValueError(f"ColourJitterPerturbation.channel_order must be 'rgb' or 'bgr', got {channel_order!r}")
        if len(mean) != 3 or len(std) != 3:
            raise ValueError(f'ColourJitterPerturbation needs 3 channel mean and std, got {mean} and {std}')
        self.brightness, self.contrast, self.saturation, self.hue = brightness, contrast, saturation, hue
        self.channel_order = channel_order
        self.register_buffer('mean', torch.tensor(mean, dtype=torch.float32).view(1, 3, 1, 1), persistent=False)
        self.register_buffer('std', torch.tensor(std, dtype=torch.float32).view(1, 3, 1, 1), persistent=False)
        order = slice(None) if channel_order == 'rgb' else slice(None, None, -1)
        rgb_to_yiq = torch.tensor(_RGB_TO_YIQ, dtype=torch.float32)
        self.register_buffer(
            'luma', torch.tensor(_LUMA_RGB, dtype=torch.float32)[order].view(1, 3, 1, 1), persistent=False)
        self.register_buffer('to_yiq', rgb_to_yiq[:, order], persistent=False)
        self.register_buffer('from_yiq', torch.linalg.inv(rgb_to_yiq)[order, :], persistent=False)

    def _factors(self, strength: float, batch: int, device: torch.device) -> torch.Tensor:
        return 1.0 + (2 * torch.rand(batch, 1, 1, 1, device=device) - 1) * strength

    def forward(self, imgs: torch.Tensor, cam2img: torch.Tensor,
                img_shape: Tuple[int, int]) -> Tuple[torch.Tensor, torch.Tensor]:
        """Jitter ``B x 3 x H x W`` normalised images; ``cam2img`` is returned as a copy."""
        batch = imgs.shape[0]
        mean, std = self.mean.to(imgs), self.std.to(imgs)
        pixels = imgs * std + mean
        if self.brightness > 0:
            pixels = pixels * self._factors(self.brightness, batch, imgs.device)
        if self.contrast > 0:
            grey_level = (pixels * self.luma.to(imgs)).sum(1, keepdim=True).mean((2, 3), keepdim=True)
            pixels = (pixels - grey_level) * self._factors(self.contrast, batch, imgs.device) + grey_level
        if self.saturation > 0:
            grey = (pixels * self.luma.to(imgs)).sum(1, keepdim=True)
            pixels = (pixels - grey) * self._factors(self.saturation, batch, imgs.device) + grey
        if self.hue > 0:
            angle = (2 * torch.rand(batch, device=imgs.device) - 1) * self.hue * 2 * math.pi
            cos, sin = torch.cos(angle), torch.sin(angle)
            rotation = torch.zeros(batch, 3, 3, device=imgs.device)
            rotation[:, 0, 0] = 1
            rotation[:, 1, 1], rotation[:, 1, 2], rotation[:, 2, 1], rotation[:, 2, 2] = cos, -sin, sin, cos
            transform = self.from_yiq.to(imgs) @ rotation.to(imgs) @ self.to_yiq.to(imgs)  # B x 3 x 3
            pixels = torch.einsum('bij,bjhw->bihw', transform, pixels)
        pixels = pixels.clamp(0, 255)
        return (pixels - mean) / std, cam2img.clone()
