# Cross pseudo supervision (Chen et al., CVPR 2021) extended to BEV, the paper's baseline, the method without its
# label ratio: two PON networks of one config, independently initialised; each is trained on its labeled loss and,
# on the unlabeled images, on the other's hard multi-label pseudo-labels (sigmoid > 0.5 per class, BCE, weight
# 1e-3). Data and schedule are Mean Teacher's (no conjoint rotation). network_1 is evaluated: it starts from
# exactly the weights a sup-only run of the same seed starts from (network_2 via --cfg-options
# model.semi_test_cfg.predict_on=network_2).
_base_ = ['./mean-teacher_pon_r50-fpn_8xb4-25e.py', '../../_base_/models/cps.py']

model = dict(
    _base_.cps, _delete_=True, segmentor=_base_.model.segmentor, data_preprocessor=_base_.model.data_preprocessor)

custom_hooks = []
val_cfg = dict(_delete_=True, type='ValLoop')
default_hooks = dict(checkpoint=dict(save_best='mIoU'))
