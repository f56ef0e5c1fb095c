# CPS baseline sized for a 2-core CPU on the synthetic world at 10 % labels: the method of
# cps_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py on the CPU Mean Teacher
# config's model, data and 2,000-iteration schedule.
_base_ = ['./mean-teacher_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py']

model = dict(
    _delete_=True,
    type='CPSSegmentor',
    segmentor=_base_.model.segmentor,
    data_preprocessor=_base_.model.data_preprocessor,
    pseudo_label_loss=dict(type='BEVPseudoLabelLoss', threshold=0.5, criterion='bce', loss_weight=1e-3),
    semi_train_cfg=dict(sup_weight=1.0),
    semi_test_cfg=dict(predict_on='network_1'))

custom_hooks = []
val_cfg = dict(_delete_=True, type='ValLoop')
default_hooks = dict(checkpoint=dict(save_best='mIoU'))
