# Perturbation comparison: the student sees the flipped, colour-jittered copy.
# Otherwise the method at 10 % labels (../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py).
_base_ = ['../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py']

model = dict(perturbations=[dict(type='HorizontalFlipPerturbation'), dict(type='ColourJitterPerturbation')])
