# Protocol method "semibevseg-normalised" at 10 % labels (beyond the paper): Semi-BEVseg with consistency
# weights set relative to the supervised gradient. With the paper's lambda1 = 2e-3 and lambda2 = 2e-4 on
# mean-reduced squared errors, the gradient of the unlabeled terms is ~0.2 % of the supervised one
# (tools/analysis_tools/loss_gradients.py on the paper-weighted run's iteration-800 checkpoint, 10 %, seed 0,
# 8 training batches: L_sc 4.6e-4 and L_fc 2.0e-3 of the supervised gradient norm), so the unlabeled images
# barely steer the update. Here L_sc's gradient matches the supervised one and L_fc's is a tenth of it at that
# checkpoint (the paper's lambda1 : lambda2 = 10 : 1): lambda1 = 2e-3 / 4.6e-4 = 4.4, lambda2 = 0.1 x 2e-4 /
# 2.0e-3 = 0.01. Fixed before any run of this method, from training batches only.
_base_ = ['./semibevseg_pon_r18-fpn_1xb2-protocol_semi-0.1-synthetic-3way.py']

model = dict(seg_consistency_loss=dict(loss_weight=4.4), feature_consistency_loss=dict(loss_weight=0.01))
