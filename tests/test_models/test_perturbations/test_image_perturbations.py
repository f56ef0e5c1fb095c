"""Student-view perturbations: the flip with its K, and colour jitter on normalised tensors."""
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.models.perturbations import ColourJitterPerturbation, HorizontalFlipPerturbation
from projects.SemiBEVSeg.semibevseg.structures import flip_bev

MEAN = torch.tensor([123.675, 116.28, 103.53]).view(1, 3, 1, 1)
STD = torch.tensor([58.395, 57.12, 57.375]).view(1, 3, 1, 1)
K = torch.tensor([[[200.0, 0.0, 101.0], [0.0, 190.0, 60.0], [0.0, 0.0, 1.0]]]).repeat(2, 1, 1)


def normalised(pixels: torch.Tensor) -> torch.Tensor:
    return (pixels - MEAN) / STD


def test_flip_mirrors_images_and_principal_point_on_copies() -> None:
    imgs = torch.randn(2, 3, 16, 40)
    before_imgs, before_K = imgs.clone(), K.clone()
    flipped, flipped_K = HorizontalFlipPerturbation()(imgs, K, (16, 40))
    torch.testing.assert_close(flipped, imgs.flip(-1))
    torch.testing.assert_close(flipped_K[:, 0, 2], 40 - K[:, 0, 2])
    torch.testing.assert_close(flipped_K[:, :, :2], K[:, :, :2])
    torch.testing.assert_close(imgs, before_imgs)
    torch.testing.assert_close(K, before_K)
    bev = torch.randn(2, 4, 6, 8)
    torch.testing.assert_close(HorizontalFlipPerturbation().align_to_student(bev), flip_bev(bev))
    with pytest.raises(ValueError, match='pad_size_divisor=1'):
        HorizontalFlipPerturbation()(imgs, K, (16, 36))


def test_zero_jitter_is_the_identity() -> None:
    imgs = normalised(torch.randint(0, 256, (2, 3, 8, 8)).float())
    jitter = ColourJitterPerturbation(brightness=0.0, contrast=0.0, saturation=0.0, hue=0.0)
    out, out_K = jitter(imgs, K, (8, 8))
    torch.testing.assert_close(out, imgs, atol=1e-5, rtol=0)
    assert out_K is not K and torch.equal(out_K, K)
    bev = torch.randn(2, 4, 6, 8)
    assert jitter.align_to_student(bev) is bev


def test_grey_stays_grey_and_colours_change() -> None:
    torch.manual_seed(0)
    grey = normalised(torch.full((2, 3, 8, 8), 90.0))
    out, _ = ColourJitterPerturbation()(grey, K, (8, 8))
    pixels = out * STD + MEAN
    torch.testing.assert_close(pixels[:, 0], pixels[:, 1], atol=1e-3, rtol=0)
    torch.testing.assert_close(pixels[:, 1], pixels[:, 2], atol=1e-3, rtol=0)
    colourful = normalised(torch.rand(2, 3, 8, 8) * 255)
    before = colourful.clone()
    out, _ = ColourJitterPerturbation()(colourful, K, (8, 8))
    assert (out - colourful).abs().mean() > 0.05
    torch.testing.assert_close(colourful, before)


def test_brightness_factor_is_per_image_and_bounded() -> None:
    torch.manual_seed(1)
    pixels = torch.rand(64, 3, 4, 4) * 100 + 50
    out, _ = ColourJitterPerturbation(
        brightness=0.4, contrast=0.0, saturation=0.0, hue=0.0)(normalised(pixels), K.repeat(32, 1, 1), (4, 4))
    ratio = (out * STD + MEAN) / pixels
    per_image = ratio.flatten(1)
    torch.testing.assert_close(per_image.min(1).values, per_image.max(1).values, atol=1e-4, rtol=0)
    assert per_image.min() >= 0.6 - 1e-4 and per_image.max() <= 1.4 + 1e-4 and per_image[:, 0].std() > 0.1


def test_bad_jitter_arguments_are_named() -> None:
    with pytest.raises(ValueError, match='hue'):
        ColourJitterPerturbation(hue=0.7)
    with pytest.raises(ValueError, match='channel_order'):
        ColourJitterPerturbation(channel_order='hsv')
