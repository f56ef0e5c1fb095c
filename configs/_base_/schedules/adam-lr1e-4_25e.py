# Semi-BEVseg's supervised optimisation: Adam, lr 1e-4, 25 epochs with lr x0.5 after epoch 15, 8 GPUs x 4
# images. x0.5 is the reference code's MultiStepLR; the paper's text says 1e-4 -> 1e-5 after 15 epochs
# (x0.1, --cfg-options param_scheduler.0.gamma=0.1). Counted in iterations: here of the 100 % model
# (168,048 train images / 32 = 5,251 per epoch). The sup-only configs of a label ratio p replace it with
# the semi run's iterations at p (semi_iters_per_epoch[p] of nus-bevseg-iters-per-epoch.py, 25 x ceil(
# unlabeled / 32)), so sup-only never trains longer than the method it is compared with. Configs using it
# set iteration-based checkpointing and logging (default_runtime counts epochs).
_base_ = ['./nus-bevseg-iters-per-epoch.py']

iters_per_epoch = 5251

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
val_cfg = dict(type='ValLoop')
test_cfg = dict(type='TestLoop')

# Global batch of the paper (8 GPUs x 4); --auto-scale-lr scales lr linearly to the actual batch.
auto_scale_lr = dict(enable=False, base_batch_size=32)
