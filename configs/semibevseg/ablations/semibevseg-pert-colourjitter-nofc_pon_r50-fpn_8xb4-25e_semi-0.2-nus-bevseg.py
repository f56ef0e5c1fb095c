# Perturbation comparison, "without L_fc" column: colour jitter as the student's perturbation
# (same K, no flip), L_sc + conjoint rotation, no BEV-feature consistency. (The flip row of that
# column is the component row semibevseg-sc-cr_..._semi-0.2.)
# Otherwise the perturbation row with L_fc at 20 % labels
# (./semibevseg-pert-colourjitter_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py) without L_fc;
# the paper runs this ablation at 20 %.
_base_ = ['./semibevseg-pert-colourjitter_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py']

model = dict(feature_consistency_loss=None)
