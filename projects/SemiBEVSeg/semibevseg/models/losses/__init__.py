from .balanced_bce_loss import PON_NUSCENES_CLASS_WEIGHTS, BalancedBCELoss
from .bev_dice_loss import BEVDiceLoss

__all__ = ['BEVDiceLoss', 'BalancedBCELoss', 'PON_NUSCENES_CLASS_WEIGHTS']
