# Iterations per epoch of Semi-BEVseg's schedule on the PON nuScenes train split (168,048 images of 698
# scenes), one value per label ratio p, shared by the semi-supervised and the sup-only configs of p.
# The first int(40 p) keyframes of each scene x 6 cameras are labeled, the rest unlabeled; one epoch is
# one pass of the global unlabeled batch (8 GPUs x 4 unlabeled = 32 images) over the unlabeled subset:
#     semi_iters_per_epoch[p] = ceil(num_unlabeled(p) / 32)
# A run trains num_epochs of them with the lr step after lr_step_epoch. Sup-only at ratio p trains the same
# number of iterations as the semi run at p (as the reference does), at the same 32 labeled images per
# iteration (8 GPUs x 4), so the two differ only in the unlabeled half of the semi batch.
semi_iters_per_epoch = {
    '0.025': 5121,  # 698 x 1 x 6 = 4,188 labeled, 163,860 unlabeled
    '0.05': 4990,  # 698 x 2 x 6 = 8,376 labeled, 159,672 unlabeled
    '0.1': 4728,  # 698 x 4 x 6 = 16,752 labeled, 151,296 unlabeled
    '0.2': 4205,  # 698 x 8 x 6 = 33,504 labeled, 134,544 unlabeled
    '0.4': 3158,  # 698 x 16 x 6 = 67,008 labeled, 101,040 unlabeled
    '0.5': 2634,  # 698 x 20 x 6 = 83,760 labeled, 84,288 unlabeled
}
# The fully supervised run (the 100 % rows): 25 epochs over all 168,048 labeled images, an epoch being what its
# DataLoader really gives: DefaultSampler (round_up) hands each of the 8 GPUs 21,006 images, cut into batches of 4
# without drop_last, so ceil(21,006 / 4) = ceil(168,048 / 32) = 5,252 iterations, the last with 2 images per GPU
# (ceil, as the table above).
sup_iters_per_epoch = 5252
num_epochs = 25
lr_step_epoch = 15  # lr x0.5 from here on (the reference code; the paper's text says 1e-4 -> 1e-5)

# Every schedule's iterations and lr steps, derived here once from the counts above ('1.0': the fully
# supervised run); the fragment of a label ratio, label-ratio-<p>_25e.py, picks its own entries.
label_ratio_iters_per_epoch = {**semi_iters_per_epoch, '1.0': sup_iters_per_epoch}
label_ratio_param_scheduler = {
    ratio: [
        dict(
            type='MultiStepLR',
            by_epoch=False,
            begin=0,
            end=num_epochs * iters,
            milestones=[lr_step_epoch * iters],
            gamma=0.5)
    ]
    for ratio, iters in label_ratio_iters_per_epoch.items()
}
# The split files of each ratio, as tools/misc/split_labeled.py names them.
label_ratio_split_files = {
    ratio:
    dict(
        labeled=f'semibevseg_infos_train_labeled-{ratio}.json',
        unlabeled=f'semibevseg_infos_train_unlabeled-{ratio}.json')
    for ratio in semi_iters_per_epoch
}
label_ratio_train_cfg = {
    ratio: dict(type='IterBasedTrainLoop', max_iters=num_epochs * iters, val_interval=iters)
    for ratio, iters in label_ratio_iters_per_epoch.items()
}
