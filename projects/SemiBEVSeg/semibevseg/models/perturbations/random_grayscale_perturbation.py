"""Random grayscale of normalised image tensors: a photometric strong view (UniMatch), K unchanged."""
from typing import Sequence, Tuple

import torch
from mmdet3d.registry import MODELS

from .base_perturbation import BasePerturbation
from .colour_jitter_perturbation import _LUMA_RGB


@MODELS.register_module()
class RandomGrayscalePerturbation(BasePerturbation):
    """With probability ``prob`` per image, replace every channel by the pixel's luma (BT.601).

    The batch arrives normalised by the data preprocessor, so the luma is taken of the de-normalised
    pixels (``mean`` / ``std`` must be the preprocessor's, in its channel order) and normalised again.

    Args:
        prob: Probability of turning an image grey.
        mean: Per-channel mean of the data preprocessor.
        std: Per-channel std of the data preprocessor.
        channel_order: ``'rgb'`` (preprocessor with ``bgr_to_rgb=True``) or ``'bgr'``.
    """

    def __init__(self,
                 prob: float = 0.2,
                 mean: Sequence[float] = (123.675, 116.28, 103.53),
                 std: Sequence[float] = (58.395, 57.12, 57.375),
                 channel_order: str = 'rgb') -> None:
        super().__init__()
        if not 0.0 <= prob <= 1.0:
            raise ValueError(f'RandomGrayscalePerturbation.prob must lie in [0, 1], got {prob}')
        if channel_order not in ('rgb', 'bgr'):
            raise ValueError(f"RandomGrayscalePerturbation.channel_order must be 'rgb' or 'bgr', got {channel_order!r}")
        if len(mean) != 3 or len(std) != 3:
            raise ValueError(f'RandomGrayscalePerturbation needs 3 channel mean and std, got {mean} and {std}')
        self.prob = prob
        luma = torch.tensor(_LUMA_RGB, dtype=torch.float32)
        luma = luma if channel_order == 'rgb' else luma.flip(0)
        self.register_buffer('luma', luma.view(1, 3, 1, 1), persistent=False)
        self.register_buffer('mean', torch.tensor(mean, dtype=torch.float32).view(1, 3, 1, 1), persistent=False)
        self.register_buffer('std', torch.tensor(std, dtype=torch.float32).view(1, 3, 1, 1), persistent=False)

    def forward(self, imgs: torch.Tensor, cam2img: torch.Tensor,
                img_shape: Tuple[int, int]) -> Tuple[torch.Tensor, torch.Tensor]:
        """Grey out some of the ``B x 3 x H x W`` normalised images; ``cam2img`` is returned as a copy."""
        mean, std = self.mean.to(imgs), self.std.to(imgs)
        grey = ((imgs * std + mean) * self.luma.to(imgs)).sum(1, keepdim=True)  # B x 1 x H x W pixel values
        grey_imgs = (grey - mean) / std
        chosen = (torch.rand(imgs.shape[0], device=imgs.device) < self.prob).view(-1, 1, 1, 1)
        return torch.where(chosen, grey_imgs, imgs), cam2img.clone()
