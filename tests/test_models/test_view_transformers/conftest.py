"""Fixtures of the view-transformer tests: a strided stack with the geometry of ResNet + FPN."""
from typing import Callable, List

import pytest
import torch
import torch.nn.functional as F


def _centre_tap(x: torch.Tensor, kernel: int, stride: int, padding: int) -> torch.Tensor:
    """A single-channel convolution whose only non-zero weight (1) is the kernel's centre."""
    weight = x.new_zeros(1, 1, kernel, kernel)
    weight[..., kernel // 2, kernel // 2] = 1
    return F.conv2d(x, weight, stride=stride, padding=padding)


def _centre_tap_pyramid(image: torch.Tensor) -> List[torch.Tensor]:
    """P3..P7 of an identity-like network with the strides and padding of ResNet + FPN.

    Stem conv 7x7 s2 p3, max-pool 3x3 s2 p1, then per stage (C3, C4, C5) a residual block whose 3x3 s2 p1
    conv and 1x1 s2 shortcut are averaged, FPN's P6 = 3x3 s2 p1 conv on C5 and P7 = the same on relu(P6).
    (FPN's lateral 1x1 convs do not move columns, and its top-down path is left out so that a level holds
    only what its own strides computed.)

    Args:
        image: ``B x 1 x H x W``.

    Returns:
        Five levels, strides 8 to 128, each ``B x 1 x ceil(H / s) x ceil(W / s)``.
    """
    x = F.max_pool2d(_centre_tap(image, 7, 2, 3), 3, 2, 1)  # stride 4
    levels = []
    for _ in range(3):
        x = (_centre_tap(x, 3, 2, 1) + _centre_tap(x, 1, 2, 0)) / 2
        levels.append(x)
    levels.append(_centre_tap(levels[-1], 3, 2, 1))
    levels.append(_centre_tap(F.relu(levels[-1]), 3, 2, 1))
    return levels


@pytest.fixture
def centre_tap_pyramid() -> Callable[[torch.Tensor], List[torch.Tensor]]:
    """:func:`_centre_tap_pyramid`: ``B x 1 x H x W`` image -> P3..P7."""
    return _centre_tap_pyramid
