# UniMatch baseline sized for a 2-core CPU on the synthetic world at 10 % labels: the method of
# unimatch_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py on the CPU Mean Teacher
# config's model, data and 2,000-iteration schedule.
_base_ = ['./mean-teacher_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py']

model = dict(
    _base_.model.segmentor,
    _delete_=True,
    type='UniMatchSegmentor',
    pseudo_label_loss=dict(type='BEVPseudoLabelLoss', threshold=0.5, confidence_threshold=0.95, criterion='bce',
                           loss_weight=1e-3),
    strong_perturbations=[
        dict(type='ColourJitterPerturbation', brightness=0.5, contrast=0.5, saturation=0.5, hue=0.25),
        dict(type='RandomGrayscalePerturbation', prob=0.2),
        dict(type='GaussianBlurPerturbation', prob=0.5, sigma_range=(0.1, 2.0)),
        dict(type='RandomErasingPerturbation', prob=0.5, area_range=(0.02, 0.4)),
    ],
    feature_dropout=0.5,
    stream_weights=(0.25, 0.25, 0.5))

custom_hooks = []
val_cfg = dict(_delete_=True, type='ValLoop')
default_hooks = dict(checkpoint=dict(save_best='mIoU'))
