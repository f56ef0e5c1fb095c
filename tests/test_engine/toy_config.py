# The toy run of toy_runner.py as a tools/train.py config (needs tests/test_engine on PYTHONPATH).
default_scope = 'mmdet3d'
custom_imports = dict(imports=['projects.SemiBEVSeg.semibevseg', 'toy_runner'], allow_failed_imports=False)
model = dict(type='ToyModel')
train_dataloader = dict(
    dataset=dict(type='ToyDataset'),
    sampler=dict(type='DefaultSampler', shuffle=True),
    batch_size=2,
    num_workers=0,
    collate_fn=dict(type='default_collate'))
optim_wrapper = dict(optimizer=dict(type='SGD', lr=0.1, momentum=0.9))
train_cfg = dict(by_epoch=False, max_iters=4)
default_hooks = dict(
    checkpoint=dict(type='AtomicCheckpointHook', interval=1, by_epoch=False),
    logger=dict(type='LoggerHook', interval=1),
    preemption=dict(type='PreemptionHook'))
visualizer = dict(type='Visualizer', vis_backends=[])
randomness = dict(seed=0)
log_level = 'INFO'
