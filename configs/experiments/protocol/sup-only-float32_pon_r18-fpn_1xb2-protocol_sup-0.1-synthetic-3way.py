# Protocol method "sup-only-float32" at 10 % labels: sup-only trained in float32 instead of bfloat16
# autocast, the accuracy-parity check of the mixed-precision default (compare with sup-only's seed spread).
_base_ = ['./sup-only_pon_r18-fpn_1xb2-protocol_sup-0.1-synthetic-3way.py']

optim_wrapper = dict(dtype='float32')
