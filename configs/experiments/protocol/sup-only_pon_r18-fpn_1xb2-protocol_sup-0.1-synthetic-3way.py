# Protocol method "sup-only" at 10 % labels: the protocol's supervised base as it is (PON on the 432 labeled
# images, 2 per iteration). Train one cell: python tools/train.py <this config> --cfg-options randomness.seed=1
_base_ = ['./_base_/protocol_sup-only.py']
