# Pi-Model (Laine & Aila, ICLR 2017) extended to BEV, the paper's baseline, the method without its label ratio:
# one network sees each unlabeled image with its own K and its horizontal flip with the flipped K, both with
# gradients; MSE between the two probability maps (the flipped one mirrored back), weight 5e-3. Data, schedule and
# the half-labeled / half-unlabeled batches are Mean Teacher's (no conjoint rotation); no EMA teacher, so the one
# network is evaluated.
_base_ = ['./mean-teacher_pon_r50-fpn_8xb4-25e.py', '../../_base_/models/pi-model.py']

model = dict(_base_.model.segmentor, _delete_=True, **_base_.pi_model)

custom_hooks = []
val_cfg = dict(_delete_=True, type='ValLoop')
default_hooks = dict(checkpoint=dict(save_best='mIoU'))
