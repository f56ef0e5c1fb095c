# Sup-only inside the semi framework as a delta on a Semi-BEVseg model (r50 and CPU r18): no consistency
# term, so only the labeled loss trains the student (the EMA teacher follows it).     model = _base_.sup_only
sup_only = dict(seg_consistency_loss=None, feature_consistency_loss=None)
