# Protocol method "sup-only-cr-ema" at 5 % labels: the 10 % config with the 5 % subset.
_base_ = ['./sup-only-cr-ema_pon_r18-fpn_1xb2-protocol_sup-0.1-synthetic-3way.py']

train_dataloader = dict(dataset=dict(ann_file='semibevseg_infos_train_labeled-0.05.json'))
