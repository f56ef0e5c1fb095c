"""The base dataset configs build working datasets and dataloaders on the converted synthetic world."""
import os.path as osp

import pytest
import torch
from mmengine.config import Config
from mmengine.registry import init_default_scope
from mmengine.runner import Runner

from projects.SemiBEVSeg.semibevseg.structures import scale_intrinsics

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))


@pytest.mark.parametrize('config', ['nus-bevseg.py', 'synthetic-nus-bevseg.py'])
def test_config_datasets_build_and_load(config: str, converted_synthetic: dict) -> None:
    init_default_scope('mmdet3d')
    cfg = Config.fromfile(osp.join(REPO_ROOT, 'configs', '_base_', 'datasets', config))
    assert cfg.input_size == (800, 600)
    root = converted_synthetic['data_root']
    paths = dict(
        labeled_dataset=converted_synthetic['labeled_info'],
        unlabeled_dataset=converted_synthetic['unlabeled_info'],
        val_dataset=converted_synthetic['val_info'])
    for name, ann_file in paths.items():
        dataset_cfg = cfg[name].copy()
        dataset_cfg.update(data_root=root, ann_file=ann_file)
        loader = Runner.build_dataloader(
            dict(cfg.val_dataloader, dataset=dataset_cfg, num_workers=0, persistent_workers=False, batch_size=2))
        batch = next(iter(loader))
        assert tuple(batch['inputs']['img'][0].shape) == (3, 600, 800)
        sample = batch['data_samples'][0]
        assert sample.metainfo['is_labeled'] == (name != 'unlabeled_dataset')
        assert ('gt_bev_seg' in sample) == (name != 'unlabeled_dataset')
        info = loader.dataset.get_data_info(0)
        expected_k = scale_intrinsics(info['cam2img'], 800 / info['img_width'], 600 / info['img_height'])
        assert torch.allclose(torch.tensor(sample.metainfo["cam2img"], dtype=torch.float64), torch.tensor(expected_k))
