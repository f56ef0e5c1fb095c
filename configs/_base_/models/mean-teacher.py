# Mean Teacher's method as a delta on a Semi-BEVseg model (r50 and CPU r18): the segmentation consistency
# only (weight 2e-3), no BEV-feature consistency.     model = _base_.mean_teacher
mean_teacher = dict(seg_consistency_loss=dict(type='mmdet.MSELoss', loss_weight=2e-3), feature_consistency_loss=None)
