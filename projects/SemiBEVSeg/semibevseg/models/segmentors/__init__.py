from .bev_segmentor import BEVSegmentor

__all__ = ['BEVSegmentor']
