# Semi-BEVseg's supervised optimisation, apart from its length: Adam, lr 1e-4, at the paper's global batch of
# 8 GPUs x 4 images. The iterations and the lr step (x0.5 after epoch 15 of 25: the reference code's
# MultiStepLR; the paper's text says 1e-4 -> 1e-5, i.e. --cfg-options param_scheduler.0.gamma=0.1) are the
# label ratio's, label-ratio-<p>_25e.py; configs using it set iteration-based checkpointing and logging
# (default_runtime counts epochs).
optim_wrapper = dict(type='OptimWrapper', optimizer=dict(type='Adam', lr=1e-4))
val_cfg = dict(type='ValLoop')
test_cfg = dict(type='TestLoop')

# Global batch of the paper (8 GPUs x 4); --auto-scale-lr scales lr linearly to the actual batch.
auto_scale_lr = dict(enable=False, base_batch_size=32)
