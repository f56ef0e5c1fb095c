"""Cutout-like random erasing of image tensors: a strong view that keeps the image-to-BEV geometry."""
import math
from typing import Tuple

import torch
from mmdet3d.registry import MODELS

from .base_perturbation import BasePerturbation


@MODELS.register_module()
class RandomErasingPerturbation(BasePerturbation):
    """With probability ``prob`` per image, fill one random rectangle with a constant.

    The rectangle covers ``area ~ U(area_range)`` of the image with aspect ratio (height / width)
    log-uniform in ``aspect_range``, and lies fully inside the image. Pixels are hidden, none moves, so
    K and the BEV target stay those of the unperturbed image (unlike CutMix, which pastes another
    image's content and has no BEV target). Runs on the model's normalised batch because the strong
    views are made in the model (mmdet's ``RandomErasing`` is a pipeline transform of one image).

    Args:
        prob: Probability of erasing a rectangle in an image.
        area_range: ``(min, max)`` fraction of the image area, within (0, 1].
        aspect_range: ``(min, max)`` height / width ratio of the rectangle.
        fill: Value written into the normalised image (0 is the data preprocessor's mean colour).
    """

    def __init__(self,
                 prob: float = 0.5,
                 area_range: Tuple[float, float] = (0.02, 0.4),
                 aspect_range: Tuple[float, float] = (0.3, 1 / 0.3),
                 fill: float = 0.0) -> None:
        super().__init__()
        if not 0.0 <= prob <= 1.0:
            raise ValueError(f'RandomErasingPerturbation.prob must lie in [0, 1], got {prob}')
        if not 0.0 < area_range[0] <= area_range[1] <= 1.0:
            raise ValueError(f'RandomErasingPerturbation.area_range must be 0 < min <= max <= 1, got {area_range}')
        if not 0.0 < aspect_range[0] <= aspect_range[1]:
            raise ValueError(f'RandomErasingPerturbation.aspect_range must be 0 < min <= max, got {aspect_range}')
        self.prob = prob
        self.area_range = tuple(float(value) for value in area_range)
        self.aspect_range = tuple(float(value) for value in aspect_range)
        self.fill = float(fill)

    def sample_boxes(self, batch: int, height: int, width: int, device: torch.device) -> torch.Tensor:
        """``B x 4`` integer boxes ``(top, left, box_height, box_width)``, each inside the image."""
        area = self.area_range[0] + (self.area_range[1] - self.area_range[0]) * torch.rand(batch, device=device)
        log_low, log_high = math.log(self.aspect_range[0]), math.log(self.aspect_range[1])
        aspect = torch.exp(log_low + (log_high - log_low) * torch.rand(batch, device=device))
        box_height = (torch.sqrt(area * height * width * aspect)).round().clamp(1, height)
        box_width = (torch.sqrt(area * height * width / aspect)).round().clamp(1, width)
        top = ((height - box_height + 1) * torch.rand(batch, device=device)).floor()
        left = ((width - box_width + 1) * torch.rand(batch, device=device)).floor()
        return torch.stack([top, left, box_height, box_width], 1).long()

    def forward(self, imgs: torch.Tensor, cam2img: torch.Tensor,
                img_shape: Tuple[int, int]) -> Tuple[torch.Tensor, torch.Tensor]:
        """Erase a rectangle in some of the ``B x C x H x W`` images; ``cam2img`` is returned as a copy."""
        batch, _, height, width = imgs.shape
        top, left, box_height, box_width = self.sample_boxes(batch, height, width, imgs.device).unbind(1)
        rows = torch.arange(height, device=imgs.device).view(1, height, 1)
        cols = torch.arange(width, device=imgs.device).view(1, 1, width)
        inside = ((rows >= top.view(-1, 1, 1)) & (rows < (top + box_height).view(-1, 1, 1)) &
                  (cols >= left.view(-1, 1, 1)) & (cols < (left + box_width).view(-1, 1, 1)))
        chosen = torch.rand(batch, device=imgs.device) < self.prob
        erase = (inside & chosen.view(-1, 1, 1)).unsqueeze(1)  # B x 1 x H x W
        return imgs.masked_fill(erase, self.fill), cam2img.clone()
