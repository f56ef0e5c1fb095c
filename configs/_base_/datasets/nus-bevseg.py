# nuScenes, PON label protocol and split, one camera image per sample resized to 800 x 600.
# Data: python tools/create_data.py nuscenes --root-path data/nuscenes --version v1.0-trainval
#       --out-dir data/nuscenes, then python tools/misc/split_labeled.py
#       data/nuscenes/semibevseg_infos_train.json --ratios 0.025 0.05 0.1 0.2 0.4 0.5
dataset_type = 'NuScenesBEVSegDataset'
data_root = 'data/nuscenes/'
backend_args = None

batch_size = 4
num_workers = 4
input_size = (800, 600)  # (W, H): anisotropic resize of the 1600 x 900 images, K scaled per axis
bev_grid = dict(x_min=-25.0, x_max=25.0, z_min=1.0, z_max=50.0, resolution=0.25)

label_ratio = 0.1
train_ann_file = 'semibevseg_infos_train.json'
labeled_ann_file = 'semibevseg_infos_train_labeled-0.1.json'
unlabeled_ann_file = 'semibevseg_infos_train_unlabeled-0.1.json'
val_ann_file = 'semibevseg_infos_val.json'

# LoadBEVLabel passes unlabeled samples through, so one pipeline serves labeled and unlabeled data; without
# augmentation it is the test pipeline.
# backend_args go to the file-reading transforms; NuScenesBEVSegDataset (an mmengine BaseDataset) takes none.
test_pipeline = [
    dict(type='LoadBEVImage', backend_args=backend_args),
    dict(type='LoadBEVLabel', bev_grid=bev_grid, backend_args=backend_args),
    dict(type='Resize3D', scale=input_size, keep_ratio=False),
    dict(type='PackBEVSegInputs'),
]
train_pipeline = test_pipeline

# The three subsets differ in their info file, whether they carry labels, and (validation) test mode.
labeled_dataset = dict(
    type=dataset_type,
    data_root=data_root,
    ann_file=labeled_ann_file,
    with_label=True,
    bev_grid=bev_grid,
    pipeline=train_pipeline)
unlabeled_dataset = dict(labeled_dataset, ann_file=unlabeled_ann_file, with_label=False)
val_dataset = dict(labeled_dataset, ann_file=val_ann_file, test_mode=True, pipeline=test_pipeline)

# Supervised training on the labeled subset; semi-supervised configs replace the dataset and sampler.
train_dataloader = dict(
    batch_size=batch_size,
    num_workers=num_workers,
    persistent_workers=True,
    sampler=dict(type='DefaultSampler', shuffle=True),
    dataset=labeled_dataset)
val_dataloader = dict(
    batch_size=batch_size,
    num_workers=num_workers,
    persistent_workers=True,
    drop_last=False,
    sampler=dict(type='DefaultSampler', shuffle=False),
    dataset=val_dataset)
test_dataloader = val_dataloader

val_evaluator = dict(type='BEVSegMetric')
test_evaluator = val_evaluator
