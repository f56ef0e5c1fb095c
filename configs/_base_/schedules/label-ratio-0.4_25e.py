# Label ratio 0.4 (40 %) of the PON nuScenes train split: its split files (tools/misc/split_labeled.py: the
# first 16 keyframes of each of the 698 scenes x 6 cameras = 67,008 labeled, 101,040 unlabeled images) and its
# schedule, 25 epochs of ceil(101,040 / 32) = 3,158 iterations with the lr step after epoch 15, shared by the
# semi-supervised and the sup-only configs of this ratio (nus-bevseg-iters-per-epoch.py). A config of the
# ratio is _base_ = [<ratio-free method fragment>, this file] and points its datasets at the split files.
_base_ = ['./nus-bevseg-iters-per-epoch.py']

split_files = _base_.label_ratio_split_files['0.4']
iters_per_epoch = _base_.label_ratio_iters_per_epoch['0.4']
param_scheduler = _base_.label_ratio_param_scheduler['0.4']
train_cfg = _base_.label_ratio_train_cfg['0.4']
