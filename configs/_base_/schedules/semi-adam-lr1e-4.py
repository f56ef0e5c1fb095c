# Semi-BEVseg's semi-supervised optimisation, apart from its length: the supervised one (Adam, lr 1e-4) at the
# paper's batch of 8 GPUs x (4 labeled + 4 unlabeled) images, validating teacher and student. The length is
# the label ratio's, label-ratio-<p>_25e.py: 25 epochs over the UNLABELED set, lr x0.5 after epoch 15, one
# epoch being one pass of the global unlabeled batch over the unlabeled subset:
#     iters_per_epoch = ceil(num_unlabeled / (num_gpus * unlabeled_per_gpu))
#     max_iters = 25 * iters_per_epoch, lr milestone = 15 * iters_per_epoch
# (the loop counts iterations: the half-labeled / half-unlabeled sampler is infinite). On G GPUs with b
# unlabeled images each, recompute with G * b in place of 32 and pass
#     --cfg-options train_cfg.max_iters=M train_cfg.val_interval=E default_hooks.checkpoint.interval=E \
#                   param_scheduler.0.end=M param_scheduler.0.milestones=[S]
# (E = iters_per_epoch, M = 25 E, S = 15 E); the lr stays 1e-4 per the paper (--auto-scale-lr rescales it
# to the actual global batch if wanted).
_base_ = ['./adam-lr1e-4.py']

# Evaluates the teacher and the student; metrics arrive as teacher/<key> and student/<key>.
val_cfg = dict(type='mmdet.TeacherStudentValLoop')

# Global batch of the paper (8 GPUs x 8 images, half unlabeled).
auto_scale_lr = dict(base_batch_size=64)
