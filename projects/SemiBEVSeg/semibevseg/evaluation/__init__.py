from .metrics import BEVSegMetric, DumpBEVSegPredictions, load_bev_predictions

__all__ = ['BEVSegMetric', 'DumpBEVSegPredictions', 'load_bev_predictions']
