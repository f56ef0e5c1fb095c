# Conjoint rotation with zero (black) border instead of replicate.
# Otherwise the method at 20 % labels (../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py);
# the paper runs this ablation at 20 %.
_base_ = ['../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py']

# ConjointRotation selected by type.
train_pipeline = [dict(step, border_mode='zero') if step['type'] == 'ConjointRotation' else step
                  for step in _base_.train_pipeline]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
