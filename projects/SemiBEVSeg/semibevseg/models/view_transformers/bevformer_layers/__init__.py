from .bevformer_encoder_layer import BEVFormerEncoderLayer
from .pillar_cross_attention import PillarCrossAttention
from .pillar_reference_points import (bev_self_reference_points, level_reference_points, pillar_points,
                                      project_pillar_points)

__all__ = [
    'BEVFormerEncoderLayer', 'PillarCrossAttention', 'bev_self_reference_points', 'level_reference_points',
    'pillar_points', 'project_pillar_points'
]
