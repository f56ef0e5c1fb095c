from .bev_palette import BEV_PALETTE
from .nuscenes_bevseg_dataset import NuScenesBEVSegDataset
from .transforms import *  # noqa: F401,F403
from .transforms import __all__ as _transforms_all

__all__ = ['BEV_PALETTE', 'NuScenesBEVSegDataset'] + list(_transforms_all)
