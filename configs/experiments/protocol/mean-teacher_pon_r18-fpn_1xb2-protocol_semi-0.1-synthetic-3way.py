# Protocol method "mean-teacher" at 10 % labels: the semi base with the segmentation consistency only
# (L_sc 2e-3 under the horizontal flip), no BEV-feature consistency and no conjoint rotation: the training
# pipeline is the test one. The teacher is evaluated.
_base_ = ['./_base_/protocol_semi.py']

train_pipeline = _base_.test_pipeline
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))

model = dict(seg_consistency_loss=dict(type='mmdet.MSELoss', loss_weight=2e-3), feature_consistency_loss=None)
