# UniMatch (Yang et al., CVPR 2023) extended to BEV, the paper's baseline, the method without its label ratio. The
# teacher is the network itself on the weak view (the unlabeled image as loaded, its own K; detached, as
# UniMatch): per-class pseudo-labels sigmoid > 0.5, kept where max(p, 1 - p) >= 0.95. They train two strong views
# (photometric only, so K and the BEV target stay: colour jitter, grayscale, blur, Cutout-like erasing; UniMatch's
# CutMix has no BEV target) and a feature-perturbation stream (Dropout2d 0.5 on the weak view's BEV feature),
# weighted 0.25 / 0.25 / 0.5 as UniMatch, times the consistency weight 1e-3 (BCE). Data and schedule are Mean
# Teacher's (no conjoint rotation); the one network is evaluated.
_base_ = ['./mean-teacher_pon_r50-fpn_8xb4-25e.py', '../../_base_/models/unimatch.py']

model = dict(_base_.model.segmentor, _delete_=True, **_base_.unimatch)

custom_hooks = []
val_cfg = dict(_delete_=True, type='ValLoop')
default_hooks = dict(checkpoint=dict(save_best='mIoU'))
