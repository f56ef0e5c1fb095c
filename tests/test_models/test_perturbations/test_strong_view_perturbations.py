"""UniMatch's photometric strong views: grayscale, Gaussian blur, Cutout-like erasing keep K and geometry."""
import pytest
import torch

from projects.SemiBEVSeg.semibevseg.models.perturbations.gaussian_blur_perturbation import GaussianBlurPerturbation
from projects.SemiBEVSeg.semibevseg.models.perturbations.random_erasing_perturbation import RandomErasingPerturbation
from projects.SemiBEVSeg.semibevseg.models.perturbations.random_grayscale_perturbation import \
    RandomGrayscalePerturbation

MEAN = torch.tensor([123.675, 116.28, 103.53]).view(1, 3, 1, 1)
STD = torch.tensor([58.395, 57.12, 57.375]).view(1, 3, 1, 1)
HEIGHT, WIDTH = 24, 40


def normalised_batch(batch: int = 4, seed: int = 0) -> torch.Tensor:
    pixels = torch.randint(0, 256, (batch, 3, HEIGHT, WIDTH), generator=torch.Generator().manual_seed(seed)).float()
    return (pixels - MEAN) / STD


def intrinsics(batch: int = 4) -> torch.Tensor:
    return torch.tensor([[30.0, 0.0, 17.0], [0.0, 28.0, 11.0], [0.0, 0.0, 1.0]]).repeat(batch, 1, 1)


ALWAYS = [
    RandomGrayscalePerturbation(prob=1.0),
    GaussianBlurPerturbation(prob=1.0),
    RandomErasingPerturbation(prob=1.0)
]


@pytest.mark.parametrize('perturbation', ALWAYS, ids=lambda p: type(p).__name__)
def test_inputs_are_left_alone_and_K_is_an_equal_copy(perturbation) -> None:
    imgs, cam2img = normalised_batch(), intrinsics()
    imgs_before, cam2img_before = imgs.clone(), cam2img.clone()
    out_imgs, out_cam2img = perturbation(imgs, cam2img, (HEIGHT, WIDTH))
    torch.testing.assert_close(imgs, imgs_before)
    torch.testing.assert_close(out_cam2img, cam2img_before)
    assert out_cam2img.data_ptr() != cam2img.data_ptr()
    assert out_imgs.shape == imgs.shape and not torch.equal(out_imgs, imgs)
    # Photometric: BEV maps need no alignment.
    bev = torch.rand(2, 3, 5, 6)
    assert perturbation.align_to_student(bev) is bev


@pytest.mark.parametrize(
    'perturbation',
    [RandomGrayscalePerturbation(prob=0.0),
     GaussianBlurPerturbation(prob=0.0),
     RandomErasingPerturbation(prob=0.0)],
    ids=lambda p: type(p).__name__)
def test_probability_zero_is_the_identity(perturbation) -> None:
    imgs = normalised_batch()
    torch.testing.assert_close(perturbation(imgs, intrinsics(), (HEIGHT, WIDTH))[0], imgs)


def test_grayscale_sets_every_channel_to_the_luma_and_picks_images_with_its_probability() -> None:
    imgs = normalised_batch()
    grey, _ = RandomGrayscalePerturbation(prob=1.0)(imgs, intrinsics(), (HEIGHT, WIDTH))
    pixels, grey_pixels = imgs * STD + MEAN, grey * STD + MEAN
    luma = 0.299 * pixels[:, 0] + 0.587 * pixels[:, 1] + 0.114 * pixels[:, 2]  # RGB order (bgr_to_rgb=True)
    for channel in range(3):
        torch.testing.assert_close(grey_pixels[:, channel], luma, atol=1e-3, rtol=0)
    torch.manual_seed(0)
    many = normalised_batch(batch=400)
    out, _ = RandomGrayscalePerturbation(prob=0.2)(many, intrinsics(400), (HEIGHT, WIDTH))
    changed = (out != many).flatten(1).any(1).float().mean().item()
    assert 0.13 < changed < 0.27


def test_blur_keeps_constants_and_spreads_an_impulse_as_a_centred_gaussian() -> None:
    constant = torch.full((2, 3, HEIGHT, WIDTH), 0.7)
    blurred, _ = GaussianBlurPerturbation(prob=1.0)(constant, intrinsics(2), (HEIGHT, WIDTH))
    torch.testing.assert_close(blurred, constant)

    sigma = 1.5
    impulse = torch.zeros(1, 3, HEIGHT, WIDTH)
    impulse[:, :, 12, 20] = 1.0
    blurred, _ = GaussianBlurPerturbation(prob=1.0, sigma_range=(sigma, sigma))(impulse, intrinsics(1), (HEIGHT, WIDTH))
    image = blurred[0, 0]
    assert image.sum().item() == pytest.approx(1.0, abs=1e-5)
    rows, cols = torch.meshgrid(torch.arange(HEIGHT).float(), torch.arange(WIDTH).float(), indexing='ij')
    # Centred on the impulse (no half-pixel shift: the geometry is kept) with variance sigma^2 per axis.
    assert (image * rows).sum().item() == pytest.approx(12.0, abs=1e-4)
    assert (image * cols).sum().item() == pytest.approx(20.0, abs=1e-4)
    assert (image * (cols - 20)**2).sum().item() == pytest.approx(sigma**2, rel=0.02)
    offsets = torch.arange(-2, 3).float()
    expected = torch.exp(-0.5 * (offsets / sigma)**2)
    torch.testing.assert_close(image[12, 18:23] / image[12, 20], expected, atol=1e-4, rtol=0)


def test_erasing_fills_one_rectangle_inside_the_image_and_nothing_else() -> None:
    torch.manual_seed(0)
    imgs = normalised_batch(batch=64)
    erasing = RandomErasingPerturbation(prob=1.0, area_range=(0.05, 0.3), fill=0.0)
    out, _ = erasing(imgs, intrinsics(64), (HEIGHT, WIDTH))
    for before, after in zip(imgs, out):
        erased = (after != before).any(0)
        rows, cols = erased.nonzero(as_tuple=True)
        box = torch.zeros_like(erased)
        box[rows.min():rows.max() + 1, cols.min():cols.max() + 1] = True
        # One axis-aligned rectangle (pixels that already held the fill value may look unchanged).
        assert not (erased & ~box).any()
        assert (after[:, box] == 0).all()
        torch.testing.assert_close(after[:, ~box], before[:, ~box])
        area = box.float().mean().item()
        assert 0.03 < area < 0.34  # the requested fraction, up to rounding and clamping at the border


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match='RandomGrayscalePerturbation.prob'):
        RandomGrayscalePerturbation(prob=1.5)
    with pytest.raises(ValueError, match='sigma_range'):
        GaussianBlurPerturbation(sigma_range=(0.0, 1.0))
    with pytest.raises(ValueError, match='area_range'):
        RandomErasingPerturbation(area_range=(0.5, 0.2))
    with pytest.raises(ValueError, match='aspect_range'):
        RandomErasingPerturbation(aspect_range=(0.0, 2.0))
