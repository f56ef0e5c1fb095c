# The project's synthetic nuScenes-format world (1600 x 900 cameras, its own scene split), for CPU runs.
# Data: python tools/create_data.py synthetic --out-dir data/synthetic-nuscenes, then
#       python tools/create_data.py nuscenes --root-path data/synthetic-nuscenes --version v1.0-mini
#       --out-dir data/synthetic-nuscenes, then tools/misc/split_labeled.py as for nuScenes.
_base_ = ['./nus-bevseg.py']

data_root = 'data/synthetic-nuscenes/'
batch_size = 2
num_workers = 2

labeled_dataset = dict(data_root=data_root)
unlabeled_dataset = dict(data_root=data_root)
val_dataset = dict(data_root=data_root)
train_dataloader = dict(batch_size=batch_size, num_workers=num_workers, dataset=dict(data_root=data_root))
val_dataloader = dict(batch_size=batch_size, num_workers=num_workers, dataset=dict(data_root=data_root))
test_dataloader = val_dataloader
