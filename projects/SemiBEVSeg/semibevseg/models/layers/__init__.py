from .channels_last_group_norm import FLOAT32_MAX_CHANNELS, ChannelsLastGroupNorm

__all__ = ['ChannelsLastGroupNorm', 'FLOAT32_MAX_CHANNELS']
