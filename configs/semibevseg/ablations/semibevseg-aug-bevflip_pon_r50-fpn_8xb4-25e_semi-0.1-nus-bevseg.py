# Ablation aug-bevflip at 10 % labels on nuScenes: the ablation without its label ratio
# (./_base_/aug-bevflip_pon_r50-fpn_8xb4-25e.py) on this ratio's split files
# for this ratio's schedule (../../_base_/schedules/label-ratio-0.1_25e.py).
_base_ = ['./_base_/aug-bevflip_pon_r50-fpn_8xb4-25e.py', '../../_base_/schedules/label-ratio-0.1_25e.py']

labeled_dataset = dict(_base_.labeled_dataset, ann_file=_base_.split_files.labeled)
unlabeled_dataset = dict(_base_.unlabeled_dataset, ann_file=_base_.split_files.unlabeled)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
default_hooks = dict(checkpoint=dict(interval=_base_.iters_per_epoch))
