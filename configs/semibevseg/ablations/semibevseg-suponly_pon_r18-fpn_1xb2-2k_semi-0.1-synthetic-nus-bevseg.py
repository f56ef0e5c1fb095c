# Sup-only inside the semi framework on the CPU-sized synthetic setting: no consistency, no conjoint
# rotation; the same labeled batches as the method, and an EMA teacher of the supervised student, so the
# method's teacher can be compared with an EMA of plain supervision at equal iterations.
_base_ = ['../semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py']

model = dict(seg_consistency_loss=None, feature_consistency_loss=None)
# Element 3 is ConjointRotation; with prob 0 it returns every sample untouched (no warp).
train_pipeline = _base_.train_pipeline
train_pipeline[3].prob = 0.0
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))
