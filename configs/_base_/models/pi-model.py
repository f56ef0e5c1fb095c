# Pi-Model's method on a PON segmentor (the baselines at r50 and the CPU r18 apply it to their segmentor):
#     model = dict(_base_.model.segmentor, _delete_=True, **_base_.pi_model)
# One network sees each unlabeled image and its horizontal flip, both with gradients; MSE between the two
# probability maps (the flipped one mirrored back), weight 5e-3.
pi_model = dict(
    type='PiModelSegmentor',
    consistency_loss=dict(type='mmdet.MSELoss', loss_weight=5e-3),
    perturbations=[dict(type='HorizontalFlipPerturbation')])
