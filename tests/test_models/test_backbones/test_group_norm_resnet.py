"""PON's backbone variant: BN stem, GroupNorm blocks initialised from an ImageNet-style BN checkpoint."""
import pytest
import torch
from mmdet.models.backbones import ResNet
from torch import nn

from projects.SemiBEVSeg.semibevseg.models.backbones import GroupNormResNet


def test_stem_is_batchnorm_and_every_block_norm_is_groupnorm_16() -> None:
    backbone = GroupNormResNet(depth=50, out_indices=(1, 2, 3))
    assert isinstance(backbone.norm1, nn.BatchNorm2d)
    block_norms = [
        m for name, m in backbone.named_modules()
        if name.startswith('layer') and isinstance(m, (nn.GroupNorm, nn.modules.batchnorm._BatchNorm))
    ]
    assert len(block_norms) == 3 * 16 + 4  # three per bottleneck plus one per downsample
    assert all(isinstance(m, nn.GroupNorm) and m.num_groups == 16 for m in block_norms)
    outs = backbone(torch.randn(1, 3, 64, 96))
    assert [tuple(o.shape[1:]) for o in outs] == [(512, 8, 12), (1024, 4, 6), (2048, 2, 3)]


def test_bn_checkpoint_initialises_groupnorm_affine_and_loads_the_rest(tmp_path) -> None:
    torch.manual_seed(0)
    reference = ResNet(depth=18)
    with torch.no_grad():
        for module in reference.modules():
            if isinstance(module, nn.BatchNorm2d):
                module.weight.uniform_(0.5, 1.5)
                module.bias.uniform_(-0.5, 0.5)
                module.running_mean.uniform_(-1, 1)
    state = {key: value for key, value in reference.state_dict().items()}
    state['fc.weight'] = torch.zeros(1000, 512)  # a torchvision checkpoint carries the classifier too
    path = tmp_path / 'resnet18_imagenet.pth'
    torch.save(state, path)

    backbone = GroupNormResNet(depth=18, bn_checkpoint=str(path))
    backbone.init_weights()
    assert torch.equal(backbone.conv1.weight, reference.conv1.weight)
    assert torch.equal(backbone.norm1.running_mean, reference.norm1.running_mean)  # stem BN loads fully
    assert torch.equal(backbone.layer2[0].conv2.weight, reference.layer2[0].conv2.weight)
    for gn, bn in [(backbone.layer1[1].norm2, reference.layer1[1].norm2),
                   (backbone.layer3[0].downsample[1], reference.layer3[0].downsample[1])]:
        assert isinstance(gn, nn.GroupNorm) and isinstance(bn, nn.BatchNorm2d)
        assert torch.equal(gn.weight, bn.weight) and torch.equal(gn.bias, bn.bias)
    report = backbone.load_bn_checkpoint(str(path))
    assert report['missing'] == [] and report['unexpected'] == []


def test_missing_checkpoint_names_the_path() -> None:
    backbone = GroupNormResNet(depth=18, bn_checkpoint='checkpoints/not_here.pth')
    with pytest.raises(FileNotFoundError, match='checkpoints/not_here.pth'):
        backbone.init_weights()


def test_frozen_bn_variant_is_plain_mmdet_config() -> None:
    # The stock variant needs no code: mmdet's ResNet with frozen BN statistics and affine parameters.
    backbone = ResNet(depth=18, norm_cfg=dict(type='BN', requires_grad=False), norm_eval=True)
    backbone.train()
    assert all(not m.training for m in backbone.modules() if isinstance(m, nn.BatchNorm2d))
    assert all(not p.requires_grad for m in backbone.modules() if isinstance(m, nn.BatchNorm2d) for p in m.parameters())
