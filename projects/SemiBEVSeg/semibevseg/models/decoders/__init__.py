from .pon_top_down_decoder import PONTopDownDecoder, UpsamplingBottleneck

__all__ = ['PONTopDownDecoder', 'UpsamplingBottleneck']
