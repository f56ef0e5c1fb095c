# Semi-BEVseg (Zhu et al., ICRA 2024) with PON on nuScenes, the method without its label ratio: Mean Teacher (EMA
# decay ramped up to 0.999), segmentation consistency (lambda1 = 2e-3) and BEV-feature consistency (lambda2 = 2e-4)
# between the teacher on an unlabeled image and the student on its horizontal flip, and conjoint rotation (p 0.5,
# |alpha| <= 35 deg) on labeled and unlabeled images. Every batch is half labeled, half unlabeled ("8xb4": 8 GPUs x
# (4 labeled + 4 unlabeled) images); the teacher is evaluated (the student too).
# Warm start from a supervised checkpoint: --cfg-options load_from=work_dirs/<sup-only run>/iter_N.pth.
# The label ratio (split files, iterations) is the other half of a config: a config of ratio p is
#     _base_ = ['./_base_/semibevseg_pon_r50-fpn_8xb4-25e.py', '../_base_/schedules/label-ratio-<p>_25e.py']
# that points labeled_dataset / unlabeled_dataset at the ratio's split files and checkpoints every epoch.
# Ablations are written the same way: each ablation's delta on this file once, without a ratio, in
# ablations/_base_/<tag>_pon_r50-fpn_8xb4-25e.py, and ablations/semibevseg-<tag>_..._semi-<p> = [that, ratio p].
# alpha_max: the sweep at 20 % is ablations/semibevseg-alpha{15,25,45,55}_..._semi-0.2; another value is a
# fragment like ablations/_base_/alpha15_pon_r50-fpn_8xb4-25e.py (conjoint_rotation = dict(
# _base_.conjoint_rotation, alpha_max=...), the pipeline and datasets recomposed) at the ratio wanted.
_base_ = [
    '../../_base_/models/pon_r50-fpn.py', '../../_base_/datasets/nus-bevseg.py',
    '../../_base_/schedules/semi-adam-lr1e-4.py', '../../_base_/default_runtime.py'
]

batch_size = 8  # per GPU: 4 labeled + 4 unlabeled (MultiSourceSampler, source_ratio [1, 1])
input_size = _base_.input_size
bev_grid = _base_.bev_grid

# One pipeline for both subsets (LoadBEVLabel passes unlabeled samples through). The steps are named so that
# a child changes one by name and recomposes train_pipeline in this order (and the datasets with it), e.g.
#     conjoint_rotation = dict(_base_.conjoint_rotation, prob=0.0)
#     train_pipeline = [_base_.load_image, _base_.load_label, conjoint_rotation, _base_.resize, _base_.pack_inputs]
#     labeled_dataset = dict(_base_.labeled_dataset, pipeline=train_pipeline)  # and unlabeled_dataset
# Conjoint rotation runs before the resize, on the 1600 x 900 image with its own K, as in the paper and its
# reference implementation; Resize3D then scales image and K, so the geometry is that of rotating after the
# resize up to interpolation, with the bilinear warp done at full resolution. The cost, measured with
# benchmarks/data_pipeline.py (CPU ms per labeled synthetic sample, one worker, every sample rotated): 25.1
# before vs 11.0 after the resize at 256 x 144 (9.9 unrotated), 24.9 vs 12.8 at 400 x 300 (9.2), i.e. about
# +7 ms per image on average at p 0.5, small against a training step.
# The rotation is recorded in the sample metainfo as its angle and homography; the homography is in the
# pixels of the image it warped (conjoint_rotation_img_shape), the 1600 x 900 one here.
load_image = dict(type='LoadBEVImage')
load_label = dict(type='LoadBEVLabel', bev_grid=bev_grid)
conjoint_rotation = dict(type='ConjointRotation', alpha_max=35.0, prob=0.5, border_mode='replicate', bev_grid=bev_grid)
resize = dict(type='Resize3D', scale=input_size, keep_ratio=False)
pack_inputs = dict(
    type='PackBEVSegInputs',
    meta_keys=('cam2img', 'img_shape', 'ori_shape', 'img_path', 'sample_data_token', 'scene_name', 'keyframe_index',
               'is_labeled', 'camera', 'conjoint_rotation_angle', 'conjoint_rotation_homography',
               'conjoint_rotation_img_shape'))
train_pipeline = [load_image, load_label, conjoint_rotation, resize, pack_inputs]
labeled_dataset = dict(
    type='NuScenesBEVSegDataset',
    data_root=_base_.data_root,
    with_label=True,
    bev_grid=bev_grid,
    pipeline=train_pipeline)
unlabeled_dataset = dict(labeled_dataset, with_label=False)
# The dataset base's loader with the semi batch, sampler and dataset (its workers kept).
train_dataloader = dict(
    batch_size=batch_size,
    sampler=dict(_delete_=True, type='mmdet.MultiSourceSampler', batch_size=batch_size, source_ratio=[1, 1]),
    # The info files' metainfo differ in their subset name only; the datasets are the label ratio's.
    dataset=dict(_delete_=True, type='LabeledUnlabeledDataset', ignore_keys=['subset']))

segmentor = _base_.model
model = dict(
    _delete_=True,
    type='SemiBEVSegmentor',
    segmentor=segmentor,
    data_preprocessor=_base_.model.data_preprocessor,
    seg_consistency_loss=dict(type='mmdet.MSELoss', loss_weight=2e-3),
    feature_consistency_loss=dict(type='mmdet.MSELoss', loss_weight=2e-4),
    perturbations=[dict(type='HorizontalFlipPerturbation')],
    bev_augmentation=None,
    semi_train_cfg=dict(sup_weight=1.0, freeze_teacher=True),
    semi_test_cfg=dict(predict_on='teacher'))

# EMA over parameters and buffers (the stem has BatchNorm) with the reference's warm-up ramp: after update t
# teacher = a_t teacher + (1 - a_t) student, a_t = min(1 - 1/(t + 1), 0.999), so the teacher is the running
# mean of all student weights for its first 999 updates, then an EMA of decay 0.999 (t follows the
# iteration after --resume).
custom_hooks = [dict(type='EMAWarmupMeanTeacherHook', max_decay=0.999, interval=1, skip_buffer=False)]

# Checkpoints every epoch of the label ratio (its config sets the interval), keeps the best and the last one.
default_hooks = dict(checkpoint=dict(by_epoch=False, save_last=True, save_best='teacher/mIoU', rule='greater'))
