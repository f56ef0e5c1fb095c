# CPS baseline sized for a 2-core CPU on the synthetic world at 10 % labels: the method of
# cps_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py on the CPU Mean Teacher
# config's model, data and 2,000-iteration schedule.
_base_ = ['./mean-teacher_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py', '../_base_/models/cps.py']

model = dict(
    _base_.cps, _delete_=True, segmentor=_base_.model.segmentor, data_preprocessor=_base_.model.data_preprocessor)

custom_hooks = []
val_cfg = dict(_delete_=True, type='ValLoop')
default_hooks = dict(checkpoint=dict(save_best='mIoU'))
