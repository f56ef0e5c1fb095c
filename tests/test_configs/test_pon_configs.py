"""Every PON config parses, builds its model, and changes only its delta (ratio, backbone, size)."""
from pathlib import Path

import pytest
from mmdet3d.registry import MODELS
from mmdet3d.utils import register_all_modules
from mmengine.config import Config

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)

CONFIG_DIR = Path(__file__).resolve().parents[2] / 'configs' / 'pon'
RATIOS = ('0.025', '0.05', '0.1', '0.2', '0.4', '0.5')


def load(name: str) -> Config:
    return Config.fromfile(str(CONFIG_DIR / name))


@pytest.mark.parametrize('ratio', RATIOS)
def test_sup_only_configs_train_on_their_labeled_subset(ratio: str) -> None:
    cfg = load(f'pon_r50-fpn_8xb4-25e_sup-{ratio}-nus-bevseg.py')
    full = load('pon_r50-fpn_8xb4-25e_nus-bevseg.py')
    assert cfg.train_dataloader.dataset.ann_file == f'semibevseg_infos_train_labeled-{ratio}.json'
    assert full.train_dataloader.dataset.ann_file == 'semibevseg_infos_train.json'
    assert cfg.model == full.model and cfg.optim_wrapper == full.optim_wrapper
    # The semi runs' iterations at this ratio (25 x ceil(unlabeled / 32)), not the 100 % run's 25 x 5,252.
    assert cfg.train_cfg == dict(
        full.train_cfg, max_iters=25 * cfg.semi_iters_per_epoch[ratio], val_interval=cfg.semi_iters_per_epoch[ratio])
    assert cfg.train_cfg.max_iters < full.train_cfg.max_iters


def test_paper_model_and_schedule() -> None:
    cfg = load('pon_r50-fpn_8xb4-25e_nus-bevseg.py')
    model = cfg.model
    assert model.backbone.type == 'GroupNormResNet' and model.backbone.depth == 50
    # GroupNorm(16) in every block; ChannelsLastGN is nn.GroupNorm with a faster bfloat16 CPU path.
    assert model.backbone.norm_cfg == dict(type='ChannelsLastGN', num_groups=16, requires_grad=True)
    assert model.backbone.stem_norm_cfg.type == 'BN'
    assert model.neck.add_extra_convs == 'on_input' and model.neck.relu_before_extra_convs
    assert model.neck.num_outs == 5 and model.view_transformer.reference_focal_length == 630.0
    assert model.data_preprocessor.pad_size_divisor == 1
    assert cfg.optim_wrapper.optimizer == dict(type='Adam', lr=1e-4)
    max_iters, milestone = cfg.train_cfg.max_iters, cfg.param_scheduler[0].milestones[0]
    assert max_iters == 25 * cfg.iters_per_epoch and milestone == 15 * cfg.iters_per_epoch
    assert cfg.param_scheduler[0].gamma == 0.5 and cfg.train_dataloader.batch_size == 4
    assert cfg.default_hooks.checkpoint.save_best == 'mIoU' and cfg.default_hooks.checkpoint.save_last


@pytest.mark.parametrize('name, depth, in_channels', [
    ('pon_r18-fpn_8xb4-25e_nus-bevseg.py', 18, [128, 256, 512]),
    ('pon_r101-fpn_8xb4-25e_nus-bevseg.py', 101, [512, 1024, 2048]),
])
def test_backbone_children_change_only_the_backbone(name: str, depth: int, in_channels: list) -> None:
    cfg, base = load(name), load('pon_r50-fpn_8xb4-25e_nus-bevseg.py')
    assert cfg.model.backbone.depth == depth and cfg.model.neck.in_channels == in_channels
    for part in ('view_transformer', 'decoder', 'head'):
        assert cfg.model[part] == base.model[part]


@pytest.mark.parametrize('name', sorted(p.name for p in CONFIG_DIR.glob('*.py')))
def test_every_config_builds_its_model(name: str) -> None:
    register_all_modules(init_default_scope=True)
    model = MODELS.build(load(name).model)
    assert model.view_transformer.feature_shape == (98, 100)


def test_frozen_bn_variant_is_stock_mmdet() -> None:
    backbone = load('pon_r50-frozenbn-fpn_8xb4-25e_nus-bevseg.py').model.backbone
    assert backbone.type == 'mmdet.ResNet' and backbone.norm_eval
    assert backbone.norm_cfg == dict(type='BN', requires_grad=False)
    assert backbone.init_cfg.type == 'Pretrained' and 'bn_checkpoint' not in backbone
