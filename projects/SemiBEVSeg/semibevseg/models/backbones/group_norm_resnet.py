"""PON's image backbone: a ResNet with GroupNorm in its residual blocks and BatchNorm in the stem.

``mmdet.ResNet`` applies one ``norm_cfg`` to stem and blocks alike, and its ``Pretrained`` init loads
BatchNorm statistics only into BatchNorm layers; PON instead copies the ImageNet BN affine parameters
(weight, bias) into the GroupNorm layers. This subclass adds exactly those two things.
The checkpoint may be a local file, an http(s) URL or a ``torchvision://resnet50``-style name
(:mod:`.pretrained_weights`: downloaded once into torch's hub cache, hash-verified).
"""
import re
from typing import Dict, Optional

from mmdet3d.registry import MODELS
from mmdet.models.backbones import ResNet
from mmengine.logging import print_log
from mmengine.runner import CheckpointLoader
from torch import nn

from .pretrained_weights import resolve_checkpoint


def _bn_name(key: str) -> str:
    """The BatchNorm model's name of a parameter: mmdet calls a GroupNorm 'gnK' where BN is 'bnK'."""
    return re.sub(r'(^|\.)gn(\d)\.', r'\1bn\2.', key)


@MODELS.register_module()
class GroupNormResNet(ResNet):
    """mmdet ``ResNet`` with a separate stem norm and ImageNet-BN-initialised GroupNorm blocks.

    Args:
        stem_norm_cfg: Norm of the 7x7 stem (PON: BatchNorm).
        norm_cfg: Norm of the residual blocks (PON: ``dict(type='GN', num_groups=16)``).
        bn_checkpoint: ImageNet checkpoint of the BatchNorm ResNet: a local path, an http(s) URL or
            ``torchvision://resnet{18,34,50,101,152}`` (torchvision or mmdet keys, optionally under
            ``state_dict`` and/or a ``backbone.`` prefix). Convs and the stem BN load as they are, block BN
            weight/bias go into the matching GroupNorm. ``None``: random init.
        **kwargs: Everything else of ``mmdet.ResNet`` (depth, out_indices, frozen_stages, ...).
    """

    def __init__(self,
                 stem_norm_cfg: dict = dict(type='BN', requires_grad=True),
                 norm_cfg: dict = dict(type='GN', num_groups=16, requires_grad=True),
                 bn_checkpoint: Optional[str] = None,
                 **kwargs) -> None:
        # _make_stem_layer runs inside ResNet.__init__, so the stem norm must be known before it.
        self.stem_norm_cfg = stem_norm_cfg
        self.bn_checkpoint = bn_checkpoint
        if bn_checkpoint is not None and kwargs.get('init_cfg') is not None:
            raise ValueError('GroupNormResNet: give either bn_checkpoint or init_cfg, not both')
        super().__init__(norm_cfg=norm_cfg, **kwargs)

    def _make_stem_layer(self, in_channels: int, stem_channels: int) -> None:
        block_norm_cfg = self.norm_cfg
        self.norm_cfg = self.stem_norm_cfg
        try:
            super()._make_stem_layer(in_channels, stem_channels)
        finally:
            self.norm_cfg = block_norm_cfg

    def init_weights(self) -> None:
        """mmdet's init, then the ImageNet weights from :attr:`bn_checkpoint` when it is set."""
        super().init_weights()
        if self.bn_checkpoint is not None:
            self.load_bn_checkpoint(self.bn_checkpoint)

    def load_bn_checkpoint(self, spec: str) -> Dict[str, list]:
        """Load a BatchNorm ResNet checkpoint, mapping block BN affine parameters to GroupNorm.

        Args:
            spec: Local file, http(s) URL or ``torchvision://`` name (see :func:`resolve_checkpoint`).

        Returns:
            ``dict(missing=[...], unexpected=[...])`` parameter names not found / not used.

        Raises:
            FileNotFoundError: if a local ``spec`` does not exist.
            PretrainedWeightsError: a download that fails (naming the URL and where to place the file) or
                a file whose name's SHA-256 prefix does not match its content.
        """
        try:
            path = resolve_checkpoint(spec)
        except FileNotFoundError:
            raise FileNotFoundError(
                f'GroupNormResNet.bn_checkpoint: {spec!r} does not exist; place an ImageNet ResNet-{self.depth} '
                f'checkpoint there, use torchvision://resnet{self.depth} (downloaded once) or set '
                'bn_checkpoint=None') from None
        checkpoint = CheckpointLoader.load_checkpoint(path, map_location='cpu')
        source = checkpoint.get('state_dict', checkpoint)
        source = {re.sub(r'^(module\.)?(backbone\.)?', '', key): value for key, value in source.items()}
        target = self.state_dict()
        loaded = {}
        for key, value in target.items():
            candidate = key if key in source else _bn_name(key)
            if candidate in source and source[candidate].shape == value.shape:
                loaded[key] = source[candidate]
        missing = sorted(set(target) - set(loaded))
        used = {_bn_name(key) for key in loaded} | set(loaded)
        # Statistics of BN layers that became GroupNorm have no counterpart; the classifier is not used.
        group_norms = {_bn_name(name + '.') for name, m in self.named_modules() if isinstance(m, nn.GroupNorm)}
        unexpected = sorted(
            key for key in source
            if key not in used and not key.startswith('fc.') and key.rsplit('.', 1)[0] + '.' not in group_norms)
        self.load_state_dict(loaded, strict=False)
        print_log(
            f'GroupNormResNet: loaded {len(loaded)} tensors from {spec} ({path}); missing {missing}; '
            f'unused {unexpected}',
            logger='current')
        return dict(missing=missing, unexpected=unexpected)
