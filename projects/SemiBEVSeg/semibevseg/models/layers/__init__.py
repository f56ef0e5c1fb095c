from .channels_last_group_norm import (CONTIGUOUS_MAX_CHANNELS, FLOAT32_MAX_CHANNELS, ChannelsLastGroupNorm,
                                       normalise_add_relu)
from .fused_group_norm import FusedChannelsLastGroupNorm, fused_group_norm_available, load_fused_group_norm

__all__ = [
    'ChannelsLastGroupNorm', 'CONTIGUOUS_MAX_CHANNELS', 'FLOAT32_MAX_CHANNELS', 'FusedChannelsLastGroupNorm',
    'fused_group_norm_available', 'load_fused_group_norm', 'normalise_add_relu'
]
