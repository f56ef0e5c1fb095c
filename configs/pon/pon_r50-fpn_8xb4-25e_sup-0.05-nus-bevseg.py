# PON supervised only on the labeled 0.05 subset (first int(0.05 * 40) keyframes of each train scene).
# Trains as many iterations as the semi-supervised runs at 0.05 (25 epochs of ceil(unlabeled / 32)
# iterations; semi_iters_per_epoch of ../_base_/schedules/nus-bevseg-iters-per-epoch.py), at 32 labeled
# images per iteration like them, not the 100 % run's 25 x 5,251.
_base_ = ['./pon_r50-fpn_8xb4-25e_nus-bevseg.py']

train_dataloader = dict(dataset=dict(ann_file='semibevseg_infos_train_labeled-0.05.json'))

iters_per_epoch = _base_.semi_iters_per_epoch['0.05']
param_scheduler = [
    dict(
        type='MultiStepLR',
        by_epoch=False,
        begin=0,
        end=_base_.num_epochs * iters_per_epoch,
        milestones=[_base_.lr_step_epoch * iters_per_epoch],
        gamma=0.5)
]
train_cfg = dict(max_iters=_base_.num_epochs * iters_per_epoch, val_interval=iters_per_epoch)
default_hooks = dict(checkpoint=dict(interval=iters_per_epoch))
