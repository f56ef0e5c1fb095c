# UniMatch's method on a PON segmentor (the baselines at r50 and the CPU r18 apply it to their segmentor):
#     model = dict(_base_.model.segmentor, _delete_=True, **_base_.unimatch)
# Pseudo-labels of the weak view (sigmoid > 0.5, kept where max(p, 1 - p) >= 0.95) train two photometric
# strong views (K and the BEV target stay) and a Dropout2d 0.5 stream on the weak view's BEV feature,
# weighted 0.25 / 0.25 / 0.5 as UniMatch, times 1e-3 (BCE).
unimatch = dict(
    type='UniMatchSegmentor',
    pseudo_label_loss=dict(
        type='BEVPseudoLabelLoss', threshold=0.5, confidence_threshold=0.95, criterion='bce', loss_weight=1e-3),
    strong_perturbations=[
        dict(type='ColourJitterPerturbation', brightness=0.5, contrast=0.5, saturation=0.5, hue=0.25),
        dict(type='RandomGrayscalePerturbation', prob=0.2),
        dict(type='GaussianBlurPerturbation', prob=0.5, sigma_range=(0.1, 2.0)),
        dict(type='RandomErasingPerturbation', prob=0.5, area_range=(0.02, 0.4)),
    ],
    feature_dropout=0.5,
    stream_weights=(0.25, 0.25, 0.5))
