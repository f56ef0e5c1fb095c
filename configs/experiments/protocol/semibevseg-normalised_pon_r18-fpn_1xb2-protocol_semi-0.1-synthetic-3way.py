# Protocol method "semibevseg-normalised" at 10 % labels (beyond the paper): Semi-BEVseg with the consistency
# terms rescaled every step to a fixed fraction of the supervised loss
# (SemiBEVSegmentor semi_train_cfg.consistency_relative_to_supervised). With the paper's weights on
# mean-reduced squared errors the unlabeled gradient is 1e-4..1e-3 of the supervised one; here L_sc carries
# the supervised loss's value and L_fc a tenth of it (the paper's lambda1 : lambda2 = 10 : 1). Chosen once,
# before any protocol run, not tuned.
_base_ = ['./semibevseg_pon_r18-fpn_1xb2-protocol_semi-0.1-synthetic-3way.py']

model = dict(
    semi_train_cfg=dict(
        consistency_relative_to_supervised=dict(loss_seg_consistency=1.0, loss_feature_consistency=0.1)))
