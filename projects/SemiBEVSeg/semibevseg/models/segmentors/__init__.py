from .bev_segmentor import BEVSegmentor
from .semi_bev_segmentor import SemiBEVSegmentor

__all__ = ['BEVSegmentor', 'SemiBEVSegmentor']
