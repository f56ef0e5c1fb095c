# Semi-BEVseg's optimisation: Adam, lr 1e-4, 25 epochs with lr x0.5 after epoch 15, 8 GPUs x 4 images.
# Counted in iterations of the 100 % model (168,048 train images / 32 = 5,251 per epoch), so every label
# ratio gets the same number of optimisation steps as the fully supervised run. Configs using it set
# iteration-based checkpointing and logging (default_runtime counts epochs).
iters_per_epoch = 5251

optim_wrapper = dict(type='OptimWrapper', optimizer=dict(type='Adam', lr=1e-4))
param_scheduler = [
    dict(type='MultiStepLR', by_epoch=False, begin=0, end=131275, milestones=[78765], gamma=0.5)
]
train_cfg = dict(type='IterBasedTrainLoop', max_iters=131275, val_interval=iters_per_epoch)
val_cfg = dict(type='ValLoop')
test_cfg = dict(type='TestLoop')

# Global batch of the paper (8 GPUs x 4); --auto-scale-lr scales lr linearly to the actual batch.
auto_scale_lr = dict(enable=False, base_batch_size=32)
