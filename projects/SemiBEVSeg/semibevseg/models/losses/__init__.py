from .balanced_bce_loss import PON_NUSCENES_CLASS_WEIGHTS, BalancedBCELoss
from .bev_dice_loss import BEVDiceLoss
from .bev_pseudo_label_loss import BEVPseudoLabelLoss

__all__ = ['BEVDiceLoss', 'BEVPseudoLabelLoss', 'BalancedBCELoss', 'PON_NUSCENES_CLASS_WEIGHTS']
