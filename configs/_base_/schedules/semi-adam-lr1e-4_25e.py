# Semi-BEVseg's semi-supervised optimisation: Adam lr 1e-4, 25 epochs over the UNLABELED set, lr x0.5
# after epoch 15 (x0.5 is the reference code's MultiStepLR; the paper's text says 1e-4 -> 1e-5 after 15
# epochs, i.e. x0.1: --cfg-options param_scheduler.0.gamma=0.1 gives the paper's wording). One epoch is one
# pass of the global unlabeled batch over the unlabeled subset:
#     iters_per_epoch = ceil(num_unlabeled / (num_gpus * unlabeled_per_gpu))
#     max_iters = 25 * iters_per_epoch, lr milestone = 15 * iters_per_epoch
# The loop counts iterations (the half-labeled / half-unlabeled sampler is infinite), so every label-ratio
# config reads its own iterations per epoch, for the paper's setup: 8 GPUs x (4 labeled + 4 unlabeled)
# images, i.e. 32 unlabeled images per iteration, from semi_iters_per_epoch of
# nus-bevseg-iters-per-epoch.py (the sup-only configs of the same ratio read the same value). The value
# used here is the 10 % split of the PON nuScenes train set: 168,048 images, 698 scenes x 4 keyframes x 6
# cameras = 16,752 labeled, 151,296 unlabeled -> 4,728 iterations per epoch. On G GPUs with b unlabeled
# images each, recompute with G * b in place of 32 and pass
#     --cfg-options train_cfg.max_iters=M train_cfg.val_interval=E default_hooks.checkpoint.interval=E \
#                   param_scheduler.0.end=M param_scheduler.0.milestones=[S]
# (E = iters_per_epoch, M = 25 E, S = 15 E); the lr stays 1e-4 per the paper (--auto-scale-lr rescales it
# to the actual global batch if wanted).
_base_ = ['./nus-bevseg-iters-per-epoch.py']

iters_per_epoch = _base_.semi_iters_per_epoch['0.1']

optim_wrapper = dict(type='OptimWrapper', optimizer=dict(type='Adam', lr=1e-4))
param_scheduler = [
    dict(
        type='MultiStepLR',
        by_epoch=False,
        begin=0,
        end=_base_.num_epochs * iters_per_epoch,
        milestones=[_base_.lr_step_epoch * iters_per_epoch],
        gamma=0.5)
]
train_cfg = dict(type='IterBasedTrainLoop', max_iters=_base_.num_epochs * iters_per_epoch, val_interval=iters_per_epoch)
# Evaluates the teacher and the student; metrics arrive as teacher/<key> and student/<key>.
val_cfg = dict(type='mmdet.TeacherStudentValLoop')
test_cfg = dict(type='TestLoop')

# Global batch of the paper (8 GPUs x 8 images, half unlabeled).
auto_scale_lr = dict(enable=False, base_batch_size=64)
