from .bev_seg_metric import BEVSegMetric
from .dump_bev_seg_predictions import DumpBEVSegPredictions, load_bev_predictions

__all__ = ['BEVSegMetric', 'DumpBEVSegPredictions', 'load_bev_predictions']
