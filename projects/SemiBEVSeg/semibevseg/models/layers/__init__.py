from .channels_last_group_norm import CONTIGUOUS_MAX_CHANNELS, FLOAT32_MAX_CHANNELS, ChannelsLastGroupNorm

__all__ = ['ChannelsLastGroupNorm', 'CONTIGUOUS_MAX_CHANNELS', 'FLOAT32_MAX_CHANNELS']
