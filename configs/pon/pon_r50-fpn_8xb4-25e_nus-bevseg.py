# PON, fully supervised on all labeled nuScenes training images (the 100 % row of the paper's tables): the
# method (./_base_/pon_r50-fpn_8xb4-25e.py) for the 25 epochs of ../_base_/schedules/label-ratio-1.0_25e.py.
_base_ = ['./_base_/pon_r50-fpn_8xb4-25e.py', '../_base_/schedules/label-ratio-1.0_25e.py']

train_dataloader = dict(dataset=dict(ann_file=_base_.split_files.labeled))
default_hooks = dict(checkpoint=dict(interval=_base_.iters_per_epoch))
