# CPS baseline with PON at 5 % labels: the 10 % config with this ratio's split files and schedule
# (those of semibevseg_pon_r50-fpn_8xb4-25e_semi-0.05-nus-bevseg.py). 698 scenes x 2 keyframes x 6 cameras
# = 8,376 labeled, 159,672 unlabeled images; ceil(159,672 / 32) = 4,990 iterations per epoch.
_base_ = ['./cps_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py']

labeled_dataset = dict(_base_.labeled_dataset, ann_file='semibevseg_infos_train_labeled-0.05.json')
unlabeled_dataset = dict(_base_.unlabeled_dataset, ann_file='semibevseg_infos_train_unlabeled-0.05.json')
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))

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
