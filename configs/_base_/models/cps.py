# CPS's method on two PON networks of one segmentor config (the baselines at r50 and the CPU r18):
#     model = dict(_base_.cps, _delete_=True, segmentor=_base_.model.segmentor,
#                  data_preprocessor=_base_.model.data_preprocessor)
# Each network trains on the other's hard pseudo-labels (sigmoid > 0.5 per class, BCE, weight 1e-3);
# network_1 is evaluated.
cps = dict(
    type='CPSSegmentor',
    pseudo_label_loss=dict(type='BEVPseudoLabelLoss', threshold=0.5, criterion='bce', loss_weight=1e-3),
    semi_train_cfg=dict(sup_weight=1.0),
    semi_test_cfg=dict(predict_on='network_1'))
