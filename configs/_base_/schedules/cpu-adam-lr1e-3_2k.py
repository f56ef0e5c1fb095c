# The CPU configs' optimisation (sup-only and semi-supervised alike, so they compare at equal iterations):
# Adam 1e-3, 2,000 iterations with lr x0.5 at 3/4 of the run, validation and a checkpoint every 500. Held as
# cpu_* variables, not as the Runner's keys, because the semi-supervised CPU configs apply it on top of the
# r50 schedule they inherit (two bases may not define the same key).
cpu_max_iters = 2000
cpu_lr_step = 1500
cpu_val_interval = 500

# bfloat16 autocast where the CPU has AMX / AVX512-BF16 (float32 otherwise; the log says which), see
# docs/results.md for the speed and the float32-vs-bfloat16 accuracy comparison. Fused Adam (one kernel over all
# parameters; torch's default on the CPU is a Python loop of ~7 ops per tensor): 47-53 -> 11-12 ms per step for
# the sup-only CPU model's 18 M parameters on 2 threads (benchmarks/optimizer_step.py), the same update up to
# rounding.
cpu_optim_wrapper = dict(
    type='MixedPrecisionOptimWrapper',
    dtype='auto',
    optimizer=dict(type='Adam', lr=1e-3, fused=True),
    clip_grad=dict(max_norm=10.0))
cpu_param_scheduler = [
    dict(type='MultiStepLR', by_epoch=False, begin=0, end=cpu_max_iters, milestones=[cpu_lr_step], gamma=0.5)
]
cpu_train_cfg = dict(max_iters=cpu_max_iters, val_interval=cpu_val_interval)
