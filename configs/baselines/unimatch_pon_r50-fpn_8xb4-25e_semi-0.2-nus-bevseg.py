# UniMatch baseline with PON at 20 % labels: the 10 % config with this ratio's split files and schedule
# (those of semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py). 698 scenes x 8 keyframes x 6 cameras
# = 33,504 labeled, 134,544 unlabeled images; ceil(134,544 / 32) = 4,205 iterations per epoch.
_base_ = ['./unimatch_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py']

labeled_dataset = dict(_base_.labeled_dataset, ann_file='semibevseg_infos_train_labeled-0.2.json')
unlabeled_dataset = dict(_base_.unlabeled_dataset, ann_file='semibevseg_infos_train_unlabeled-0.2.json')
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))

iters_per_epoch = _base_.semi_iters_per_epoch['0.2']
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
