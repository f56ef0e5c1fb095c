# PON, fully supervised on all labeled nuScenes training images (the 100 % row of the paper's tables).
_base_ = [
    '../_base_/models/pon_r50-fpn.py', '../_base_/datasets/nus-bevseg.py', '../_base_/schedules/adam-lr1e-4_25e.py',
    '../_base_/default_runtime.py'
]

train_dataloader = dict(dataset=dict(ann_file='semibevseg_infos_train.json'))

# The schedule counts iterations: checkpoint every epoch-equivalent, keep the best and the last one.
default_hooks = dict(
    checkpoint=dict(
        by_epoch=False, interval={{_base_.iters_per_epoch}}, save_last=True, save_best='mIoU', rule='greater'))
