# The Semi-BEVseg protocol on the synthetic world (issue 17, "The experiment"): what every method of the grid
# shares. Held here once; the sup-only base (protocol_sup-only.py) and the semi-supervised base
# (protocol_semi.py) take it, and each method is a child of one of them that changes only its delta.
# Every name here starts with protocol_ so that it never collides with a key of the configs the bases extend.
#
# World: 24 scenes x 40 keyframes x 6 cameras, split 18 / 3 / 3 (train / val / test scenes), so that the
# Semi-BEVseg label rule (the first int(p * 40) keyframes of each train scene) labels exactly p of them:
#     python tools/create_data.py synthetic --out-dir data/synthetic-3way --scenes 24 --samples-per-scene 40 \
#         --val-scenes 3 --test-scenes 3 --workers 2
#     python tools/create_data.py nuscenes --root-path data/synthetic-3way --version v1.0-mini \
#         --out-dir data/synthetic-3way --workers 2
#     python tools/misc/split_labeled.py data/synthetic-3way/semibevseg_infos_train.json --ratios 0.05 0.1
# -> 4,320 training images (216 labeled at 5 %, 432 at 10 %), 720 validation and 720 test images.
#
# Input and model: the CPU PON (ResNet-18, half-width FPN, quarter-width decoder) at 256 x 144 instead of
# 400 x 300. 256 x 144 is the 1600 x 900 camera scaled by 0.16 on both axes (isotropic, unlike 400 x 300), so
# a nuScenes-like fx ~1,260 px becomes ~202 px: reference_focal_length = 630 x 256 / 800 = 201.6 keeps PON's
# five-level pyramid valid (pon_pyramid_layout: P3..P7 take 12.5-50, 6-12.5, 3-6, 1.5-3, 1-1.5 m). 200 x 150
# would not: with f = 157.5 the stride-128 level gets an empty band (1.0-1.0 m) and P7 would have to go.
#
# Budget. Measured on the 2-core dev machine while 3-5 other jobs shared it (load average 5-7.5), so only
# relative figures are usable: CPU seconds per training step (process_time, both threads; median of 5)
# sup-only 256 x 144 : 400 x 300 = 3.02 : 3.65 (0.83x) and Semi-BEVseg : sup-only at 256 x 144 = 6.01 : 3.02
# (2.0x); an evaluation forward costs ~0.22 of a training step per image. The input is not where the time
# goes: the BEV side (dense transformers, top-down decoder at 98 x 100 and 196 x 200) has a fixed size, so a
# smaller input saves ~17 %, not the 3.3x of its pixel count. From the free-core 0.8 s per 400 x 300
# step that gives ~0.66 s (sup) and ~1.5 s (semi) per iteration in float32 (measured so, before the bf16
# work landed), and about half that with bf16 autocast + channels_last on an AMX machine (the CPU configs'
# dtype 'auto'; the protocol pins float32 since session 9, see "Precision" below).
# Schedule: sup-only at 400 x 300 on all 720 images of the default world flattened at ~1,500 iterations,
# about 4 epochs of its labeled set (README). Measured with bf16 on free cores: ~0.6 s per sup-only and ~1.4 s
# per semi iteration before the fused kernels (the first grid, commit 6373a95); after them and fused Adam
# (session 8, benchmarks/quickstart_iteration_times.py) 0.35 s and 0.71 s, float32 0.57 s and 1.68 s; float32 on
# the AVX2 AMD EPYC of session 9: 0.81 s and 2.49 s (docs/benchmarks/2026-12-18/).
# Check the first run's seconds_per_iter in results.json before planning the rest; if
# sup-only's validation curve is still climbing at the end, raise protocol_max_iters here (every method
# follows). History, decided on validation curves only (test numbers of superseded runs are kept in
# docs/results.md and results/protocol_superseded/):
# - 800 iterations (lr step 600): sup-only 10 % seed 0 climbed to the end (4.2 -> 8.8 mIoU).
# - 1,600 (lr step 1,200, validation every 200): 5.5, 6.7, 8.0, 8.4, 8.1 at lr 1e-3 (a plateau from ~800),
#   then 10.0, 10.5, 12.3 after the step: still climbing by 1.8 in its last 200 iterations.
# - now 3,200 (lr step 2,400, validation every 400): 14.8 epochs of the 432 labeled images at 10 %, ~35 min
#   per sup-only and ~80 min per semi run; the 10 % grid of one seed (5 methods) is ~5 h.
# Precision: float32 on every machine, not the CPU configs' 'auto' (bfloat16 where the CPU has AMX / AVX512-BF16).
# (1) With the paper's weights the unlabeled gradient is 5e-4 to 2e-3 of the supervised one, below the rounding
# of a bfloat16 weight gradient (8-bit mantissa), which loses most of it (docs/results.md, "bfloat16 and the
# consistency gradient"). (2) 'auto' resolves per machine, and a grid must not depend on the CPU it lands on.
# float32 costs 1.6x (sup) and 2.4x (semi) per iteration on an AMX machine.
protocol_optim_wrapper = dict(dtype='float32')

protocol_data_root = 'data/synthetic-3way/'
protocol_input_size = (256, 144)  # (W, H)
protocol_reference_focal_length = 201.6
protocol_bev_grid = dict(x_min=-25.0, x_max=25.0, z_min=1.0, z_max=50.0, resolution=0.25)

# Schedule, equal for every method: iterations of 2 labeled images (+ 2 unlabeled for the semi methods),
# Adam 1e-3 (the CPU configs'), lr x0.5 at 3/4 of the run, validation (and a checkpoint, so a stopped run
# resumes) every protocol_val_interval iterations.
protocol_max_iters = 3200
protocol_val_interval = 400
protocol_lr_milestone = 2400

# Validation (model selection, curves): every 7th image of the 720 of the 3 validation scenes (7 and the 6
# cameras are coprime, so every camera appears equally often): 103 images, seconds per validation. The final
# numbers are on all 720 images of the 3 test scenes, which nothing selects on.
protocol_val_indices = list(range(0, 720, 7))
protocol_num_workers = 1  # 2 cores: one loader process, torch takes the rest

# Shared by both bases: one home for the evaluation data and the schedule (applied on top of the CPU configs'
# own keys, hence variables and not the Runner's keys: two bases may not define the same key).
protocol_test_pipeline = [
    dict(type='LoadBEVImage'),
    dict(type='LoadBEVLabel', bev_grid=protocol_bev_grid),
    dict(type='Resize3D', scale=protocol_input_size, keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]
protocol_val_dataloader = dict(
    num_workers=protocol_num_workers,
    dataset=dict(
        data_root=protocol_data_root,
        ann_file='semibevseg_infos_val.json',
        pipeline=protocol_test_pipeline,
        indices=protocol_val_indices))
protocol_test_dataloader = dict(
    num_workers=protocol_num_workers,
    dataset=dict(data_root=protocol_data_root, ann_file='semibevseg_infos_test.json', pipeline=protocol_test_pipeline))
protocol_param_scheduler = [
    dict(
        type='MultiStepLR',
        by_epoch=False,
        begin=0,
        end=protocol_max_iters,
        milestones=[protocol_lr_milestone],
        gamma=0.5)
]
protocol_train_cfg = dict(max_iters=protocol_max_iters, val_interval=protocol_val_interval)
# A checkpoint at every validation (the resume point of a stopped protocol run), the last one and the best on the
# validation scenes; each base names the metric it selects on (save_best).
protocol_checkpoint = dict(
    by_epoch=False, interval=protocol_val_interval, max_keep_ckpts=1, save_last=True, rule='greater')
