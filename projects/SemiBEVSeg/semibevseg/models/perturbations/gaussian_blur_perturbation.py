"""Random Gaussian blur of image tensors: a photometric strong view (UniMatch), K unchanged."""
import math
from typing import Tuple

import torch
import torch.nn.functional as F
from mmdet3d.registry import MODELS

from .base_perturbation import BasePerturbation


@MODELS.register_module()
class GaussianBlurPerturbation(BasePerturbation):
    """With probability ``prob`` per image, blur with an isotropic Gaussian of ``sigma ~ U(sigma_range)``.

    The blur is a separable depthwise convolution (kernel radius ``ceil(3 sigma)``, reflect padding,
    weights summing to 1). A kernel that sums to 1 commutes with the per-channel normalisation of the
    data preprocessor, so it runs on the normalised batch directly. Written here because torchvision is
    not part of the stack and mmcv's blur works on single numpy images, not batched tensors.

    Args:
        prob: Probability of blurring an image.
        sigma_range: ``(min, max)`` standard deviation in pixels of the network input.
    """

    def __init__(self, prob: float = 0.5, sigma_range: Tuple[float, float] = (0.1, 2.0)) -> None:
        super().__init__()
        if not 0.0 <= prob <= 1.0:
            raise ValueError(f'GaussianBlurPerturbation.prob must lie in [0, 1], got {prob}')
        low, high = (float(value) for value in sigma_range)
        if not 0.0 < low <= high:
            raise ValueError(f'GaussianBlurPerturbation.sigma_range must be 0 < min <= max, got {sigma_range}')
        self.prob = prob
        self.sigma_range = (low, high)

    def kernels(self, sigma: torch.Tensor, radius: int) -> torch.Tensor:
        """``B x (2 radius + 1)`` normalised 1-D Gaussian kernels of per-image ``sigma`` (``B``)."""
        offsets = torch.arange(-radius, radius + 1, device=sigma.device, dtype=sigma.dtype)
        weights = torch.exp(-0.5 * (offsets[None] / sigma[:, None])**2)
        return weights / weights.sum(1, keepdim=True)

    def forward(self, imgs: torch.Tensor, cam2img: torch.Tensor,
                img_shape: Tuple[int, int]) -> Tuple[torch.Tensor, torch.Tensor]:
        """Blur some of the ``B x C x H x W`` images; ``cam2img`` is returned as a copy."""
        batch, channels, height, width = imgs.shape
        low, high = self.sigma_range
        sigma = low + (high - low) * torch.rand(batch, device=imgs.device, dtype=imgs.dtype)
        # Reflect padding needs a radius below the image size.
        radius = min(int(math.ceil(3 * high)), height - 1, width - 1)
        kernel = self.kernels(sigma, radius).repeat_interleave(channels, 0)  # (B C) x k
        size = 2 * radius + 1
        flat = imgs.reshape(1, batch * channels, height, width)
        flat = F.conv2d(
            F.pad(flat, (radius, radius, 0, 0), mode='reflect'), kernel.view(-1, 1, 1, size), groups=batch * channels)
        flat = F.conv2d(
            F.pad(flat, (0, 0, radius, radius), mode='reflect'), kernel.view(-1, 1, size, 1), groups=batch * channels)
        chosen = (torch.rand(batch, device=imgs.device) < self.prob).view(-1, 1, 1, 1)
        return torch.where(chosen, flat.view_as(imgs), imgs), cam2img.clone()
