from .base_view_transformer import BaseViewTransformer
from .bevformer_view_transformer import BEVFormerViewTransformer
from .pon_view_transformer import DenseTransformer, DenseTransformerLayout, PONViewTransformer, pon_pyramid_layout

__all__ = [
    'BaseViewTransformer', 'BEVFormerViewTransformer', 'PONViewTransformer', 'DenseTransformer',
    'DenseTransformerLayout', 'pon_pyramid_layout'
]
