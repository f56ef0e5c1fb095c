# The fully supervised run (the 100 % rows of the paper's tables): all 168,048 images of the PON nuScenes
# train split labeled, 25 epochs of sup_iters_per_epoch iterations at 32 images per iteration (8 GPUs x 4),
# lr step after epoch 15 (nus-bevseg-iters-per-epoch.py).
_base_ = ['./nus-bevseg-iters-per-epoch.py']

split_files = dict(labeled='semibevseg_infos_train.json')
iters_per_epoch = _base_.label_ratio_iters_per_epoch['1.0']
param_scheduler = _base_.label_ratio_param_scheduler['1.0']
train_cfg = _base_.label_ratio_train_cfg['1.0']
