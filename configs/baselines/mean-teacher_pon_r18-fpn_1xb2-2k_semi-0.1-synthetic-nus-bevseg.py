# Mean Teacher baseline sized for a 2-core CPU on the synthetic world at 10 % labels: the CPU Semi-BEVseg
# config (its ResNet-18 PON at 400 x 300, 2 labeled + 2 unlabeled images per iteration, 2,000 iterations)
# with the segmentation consistency only (2e-3): no BEV-feature consistency, no conjoint rotation. It is
# the base of the other CPU baselines, so all of them compare at equal data, schedule and seed.
_base_ = [
    '../semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py', '../_base_/models/mean-teacher.py'
]

# The test pipeline is the training one without ConjointRotation.
train_pipeline = _base_.test_pipeline
labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)
unlabeled_dataset = dict(_base_.unlabeled_dataset, pipeline=train_pipeline)
train_dataloader = dict(dataset=dict(datasets=[labeled_dataset, unlabeled_dataset]))

model = _base_.mean_teacher
