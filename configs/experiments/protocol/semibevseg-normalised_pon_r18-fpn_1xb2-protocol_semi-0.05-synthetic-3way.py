# Protocol method "semibevseg-normalised" at 5 % labels: the 10 % config with the 5 % labeled / unlabeled subsets.
_base_ = ['./semibevseg-normalised_pon_r18-fpn_1xb2-protocol_semi-0.1-synthetic-3way.py']

labeled_dataset = dict(_base_.labeled_dataset, ann_file='semibevseg_infos_train_labeled-0.05.json')
unlabeled_dataset = dict(_base_.unlabeled_dataset, ann_file='semibevseg_infos_train_unlabeled-0.05.json')
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
