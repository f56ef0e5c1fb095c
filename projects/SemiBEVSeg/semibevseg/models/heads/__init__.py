from .dice_bev_head import DiceBEVHead

__all__ = ['DiceBEVHead']
