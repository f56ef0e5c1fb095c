# Mean Teacher (Tarvainen & Valpola, NeurIPS 2017) extended to BEV, the paper's baseline, the method without its
# label ratio: the Semi-BEVseg config with the segmentation consistency only (weight 2e-3), no BEV-feature
# consistency and no conjoint rotation. The teacher (EMA, decay ramped up to 0.999) sees the unlabeled image with
# its own K, the student its horizontal flip with the flipped K; both are evaluated, the teacher is reported.
# This fragment is also the data and schedule base of the other baselines (Pi-Model, CPS, UniMatch).
# A config of label ratio p is _base_ = [this file, '../_base_/schedules/label-ratio-<p>_25e.py'] that points
# labeled_dataset / unlabeled_dataset at the ratio's split files and checkpoints every epoch.
_base_ = ['../../semibevseg/_base_/semibevseg_pon_r50-fpn_8xb4-25e.py', '../../_base_/models/mean-teacher.py']

# The dataset base's pipeline, without ConjointRotation.
train_pipeline = [
    dict(type='LoadBEVImage'),
    dict(type='LoadBEVLabel', bev_grid=_base_.bev_grid),
    dict(type='Resize3D', scale=_base_.input_size, keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)

model = _base_.mean_teacher
