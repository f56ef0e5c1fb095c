from .bev_dice_loss import BEVDiceLoss
from .bev_pseudo_label_loss import BEVPseudoLabelLoss
from .class_weighted_bce_loss import PON_NUSCENES_CLASS_WEIGHTS, ClassWeightedBCELoss
from .pon_occupancy_loss import PONOccupancyLoss

__all__ = [
    'BEVDiceLoss', 'BEVPseudoLabelLoss', 'ClassWeightedBCELoss', 'PONOccupancyLoss', 'PON_NUSCENES_CLASS_WEIGHTS'
]
