from .base_view_transformer import BaseViewTransformer

__all__ = ['BaseViewTransformer']
