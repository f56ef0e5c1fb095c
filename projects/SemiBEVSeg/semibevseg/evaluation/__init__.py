from .metrics import BEVSegMetric

__all__ = ['BEVSegMetric']
