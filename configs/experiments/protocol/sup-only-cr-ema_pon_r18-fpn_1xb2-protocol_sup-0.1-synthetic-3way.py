# Protocol method "sup-only-cr-ema" at 10 % labels (a control beyond the paper): sup-only + CR, evaluated and
# selected on an exponential moving average of its weights that ramps as the Mean-Teacher methods' teacher
# does, with no unlabeled image. Semi-BEVseg's teacher against it isolates what the consistency terms add;
# it against sup-only-cr what the weight averaging alone adds. mmengine's MomentumAnnealingEMA updates with
# momentum max(0.01, 1 / (1 + k)) after its first update (a copy), k = 1, 2, ...: the teacher's ramp
# 1 - alpha_t with alpha_max = 0.99 (the protocol's semi configs), one iteration later. Buffers are averaged
# too, as the teacher's (skip_buffer=False). The checkpoint's state_dict holds the average.
_base_ = ['./sup-only-cr_pon_r18-fpn_1xb2-protocol_sup-0.1-synthetic-3way.py']

custom_hooks = [dict(type='EMAHook', ema_type='MomentumAnnealingEMA', momentum=0.01, gamma=1, update_buffers=True)]
