# PON supervised only on the labeled 0.025 subset (first int(0.025 * 40) keyframes of each train scene). Trains as
# many iterations as the semi-supervised runs at 0.025 (../_base_/schedules/label-ratio-0.025_25e.py: 25 epochs of
# ceil(unlabeled / 32) iterations), at 32 labeled images per iteration like them, not the 100 % run's 25 epochs.
_base_ = ['./_base_/pon_r50-fpn_8xb4-25e.py', '../_base_/schedules/label-ratio-0.025_25e.py']

train_dataloader = dict(dataset=dict(ann_file=_base_.split_files.labeled))
default_hooks = dict(checkpoint=dict(interval=_base_.iters_per_epoch))
