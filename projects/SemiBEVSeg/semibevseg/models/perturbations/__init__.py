from .base_perturbation import BasePerturbation
from .bev_space_augmentation import BEVSpaceAugmentation
from .colour_jitter_perturbation import ColourJitterPerturbation
from .horizontal_flip_perturbation import HorizontalFlipPerturbation

__all__ = ['BasePerturbation', 'BEVSpaceAugmentation', 'ColourJitterPerturbation', 'HorizontalFlipPerturbation']
