# Protocol method "semibevseg" at 10 % labels: the protocol's semi-supervised base as it is (Mean Teacher,
# L_sc 2e-3 + L_fc 2e-4 under the horizontal flip, conjoint rotation; 2 labeled + 2 of the 3,888 unlabeled
# images per iteration; the teacher evaluated). Train one cell:
#     python tools/train.py <this config> --cfg-options randomness.seed=1
_base_ = ['./_base_/protocol_semi.py']
