from .bev_segmentor import BEVSegmentor
from .cps_segmentor import CPSSegmentor
from .pi_model_segmentor import PiModelSegmentor
from .semi_bev_segmentor import SemiBEVSegmentor
from .two_network_segmentor import TwoNetworkSegmentor
from .unimatch_segmentor import UniMatchSegmentor

__all__ = [
    'BEVSegmentor', 'CPSSegmentor', 'PiModelSegmentor', 'SemiBEVSegmentor', 'TwoNetworkSegmentor', 'UniMatchSegmentor'
]
