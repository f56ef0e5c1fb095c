# Perturbation comparison, "without L_fc" column: the flipped, colour-jittered copy for the student,
# L_sc + conjoint rotation, no BEV-feature consistency.
# Otherwise the perturbation row with L_fc at 20 % labels
# (./semibevseg-pert-flip-colourjitter_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py) without L_fc;
# the paper runs this ablation at 20 %.
_base_ = ['./semibevseg-pert-flip-colourjitter_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py']

model = dict(feature_consistency_loss=None)
