# Label ratio 0.05 (5 %) of the PON nuScenes train split: its split files (tools/misc/split_labeled.py: the
# first 2 keyframes of each of the 698 scenes x 6 cameras = 8,376 labeled, 159,672 unlabeled images) and its
# schedule, 25 epochs of ceil(159,672 / 32) = 4,990 iterations with the lr step after epoch 15, shared by the
# semi-supervised and the sup-only configs of this ratio (nus-bevseg-iters-per-epoch.py). A config of the
# ratio is _base_ = [<ratio-free method fragment>, this file] and points its datasets at the split files.
_base_ = ['./nus-bevseg-iters-per-epoch.py']

split_files = _base_.label_ratio_split_files['0.05']
iters_per_epoch = _base_.label_ratio_iters_per_epoch['0.05']
param_scheduler = _base_.label_ratio_param_scheduler['0.05']
train_cfg = _base_.label_ratio_train_cfg['0.05']
