from .base_perturbation import BasePerturbation
from .bev_space_augmentation import BEVSpaceAugmentation
from .colour_jitter_perturbation import ColourJitterPerturbation
from .gaussian_blur_perturbation import GaussianBlurPerturbation
from .horizontal_flip_perturbation import HorizontalFlipPerturbation
from .random_erasing_perturbation import RandomErasingPerturbation
from .random_grayscale_perturbation import RandomGrayscalePerturbation

__all__ = [
    'BasePerturbation', 'BEVSpaceAugmentation', 'ColourJitterPerturbation', 'GaussianBlurPerturbation',
    'HorizontalFlipPerturbation', 'RandomErasingPerturbation', 'RandomGrayscalePerturbation'
]
