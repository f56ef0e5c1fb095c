# Mean Teacher (Tarvainen & Valpola, NeurIPS 2017) extended to BEV, the paper's baseline, at 10 % labels:
# the Semi-BEVseg config with the segmentation consistency only (weight 2e-3), no BEV-feature consistency
# and no conjoint rotation. The teacher (EMA, decay ramped up to 0.999) sees the unlabeled image with its
# own K, the student its horizontal flip with the flipped K; both are evaluated, the teacher is reported.
# This config is also the data and schedule base of the other baselines (Pi-Model, CPS, UniMatch).
_base_ = ['../semibevseg/semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py', '../_base_/models/mean-teacher.py']

# The dataset base's pipeline, without ConjointRotation.
train_pipeline = [
    dict(type='LoadBEVImage'),
    dict(type='LoadBEVLabel', bev_grid=_base_.bev_grid),
    dict(type='Resize3D', scale=_base_.input_size, keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))

model = _base_.mean_teacher
