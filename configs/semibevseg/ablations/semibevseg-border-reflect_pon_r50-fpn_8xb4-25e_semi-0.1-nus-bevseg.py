# Conjoint rotation with reflected border instead of replicate.
# Otherwise the method at 10 % labels (../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py).
_base_ = ['../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py']

train_pipeline = _base_.train_pipeline
train_pipeline[3].border_mode = 'reflect'
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
