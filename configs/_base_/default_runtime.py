default_scope = 'mmdet3d'
custom_imports = dict(imports=['projects.SemiBEVSeg.semibevseg'], allow_failed_imports=False)

default_hooks = dict(
    timer=dict(type='IterTimerHook'),
    # Every schedule of the project is iteration-based: validation metrics are logged at their iteration.
    logger=dict(type='LoggerHook', interval=50, log_metric_by_epoch=False),
    param_scheduler=dict(type='ParamSchedulerHook'),
    # mmengine's CheckpointHook with atomic writes (temporary file + rename, also last_checkpoint), a full disk
    # named with the bytes needed, and outdated checkpoints removed only after the new one is saved.
    checkpoint=dict(type='AtomicCheckpointHook', interval=1, max_keep_ckpts=3),
    sampler_seed=dict(type='DistSamplerSeedHook'),
    # Refuses a load_from / resume checkpoint that does not fit the model (mmengine loads non-strictly).
    checkpoint_compatibility=dict(type='CheckpointCompatibilityHook'),
    # A NaN / Inf loss term: 'stop' (before the optimizer step, naming term and iteration) or 'skip'.
    non_finite_loss=dict(type='NonFiniteLossHook', policy='stop'),
    # SIGTERM (slurm / Kubernetes preemption): checkpoint at the next iteration boundary, exit status 75.
    preemption=dict(type='PreemptionHook'),
    # A killed data-loader worker named with its last sample; the skip_unreadable total over workers and ranks.
    data_loader_faults=dict(type='DataLoaderFaultHook'),
    # Prediction panels, off as in mmdet3d: draw=True, or tools/test.py --show-dir DIR / --show.
    visualization=dict(type='BEVSegVisualizationHook', draw=False))

env_cfg = dict(
    cudnn_benchmark=False, mp_cfg=dict(mp_start_method='fork', opencv_num_threads=0), dist_cfg=dict(backend='nccl'))

vis_backends = [dict(type='LocalVisBackend'), dict(type='TensorboardVisBackend')]
# No fixed name: each Runner gets its own visualizer (named after its experiment), so runs in one process
# (tests, notebooks) never write into each other's folders.
visualizer = dict(type='Visualizer', vis_backends=vis_backends)

log_processor = dict(type='LogProcessor', window_size=50, by_epoch=False)
log_level = 'INFO'
randomness = dict(seed=0)
load_from = None
resume = False
