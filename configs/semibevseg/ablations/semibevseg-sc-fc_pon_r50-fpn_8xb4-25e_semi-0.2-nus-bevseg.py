# Component ablation: L_sc + L_fc, no conjoint rotation.
# Otherwise the method at 20 % labels (../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py);
# the paper reports this row at 5 / 10 / 20 / 40 %.
_base_ = ['../semibevseg_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py']

# ConjointRotation (selected by type) with prob 0 returns every sample untouched (no warp).
train_pipeline = [dict(step, prob=0.0) if step['type'] == 'ConjointRotation' else step
                  for step in _base_.train_pipeline]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
