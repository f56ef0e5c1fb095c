# Perturbation comparison (with L_fc): the student sees the flipped, colour-jittered copy.
# Otherwise the method at 20 % labels (../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py);
# the paper runs this ablation at 20 %.
_base_ = ['../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py']

model = dict(perturbations=[dict(type='HorizontalFlipPerturbation'), dict(type='ColourJitterPerturbation')])
