# Perturbation comparison (with L_fc): the student sees the flipped, colour-jittered copy.
# Otherwise the method without its ratio (../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py).
_base_ = ['../../_base_/semibevseg_pon_r50-fpn_8xb4-25e.py']

model = dict(perturbations=[dict(type='HorizontalFlipPerturbation'), dict(type='ColourJitterPerturbation')])
