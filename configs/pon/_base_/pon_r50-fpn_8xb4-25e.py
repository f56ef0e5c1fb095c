# PON supervised only on nuScenes, without its label ratio: the PON model and data at the paper's batch of
# 8 GPUs x 4 labeled images, Adam 1e-4. A config of label ratio p (1.0: all images labeled, the 100 % row) is
#     _base_ = ['./_base_/pon_r50-fpn_8xb4-25e.py', '../_base_/schedules/label-ratio-<p>_25e.py']
# that trains on the ratio's labeled split file and checkpoints every epoch.
_base_ = [
    '../../_base_/models/pon_r50-fpn.py', '../../_base_/datasets/nus-bevseg.py',
    '../../_base_/schedules/adam-lr1e-4.py', '../../_base_/default_runtime.py'
]

# The schedule counts iterations: checkpoint every epoch-equivalent (the ratio's config sets the interval),
# keep the best and the last one.
default_hooks = dict(checkpoint=dict(by_epoch=False, save_last=True, save_best='mIoU', rule='greater'))
