"""Refuse a checkpoint that does not fit the model instead of loading it half-way.

mmengine loads ``load_from`` / ``--resume`` checkpoints with ``strict=False`` and only logs the keys it
skipped, so evaluating a PON checkpoint with a BEVFormer-VT config "works" with a randomly initialised view
transformer. This hook checks the checkpoint before it reaches the model.
"""
from typing import Dict, List, Mapping, Tuple

import torch
from mmdet3d.registry import HOOKS
from mmengine.hooks import Hook
from mmengine.model import is_model_wrapper


def checkpoint_mismatches(model_state: Mapping[str, torch.Tensor],
                          checkpoint_state: Mapping[str, torch.Tensor]) -> Tuple[List[str], List[str]]:
    """Model entries a checkpoint cannot fill.

    A model entry is filled by the checkpoint entry of the same name, or of its name without the first
    module (``teacher.backbone.x`` from ``backbone.x``: a semi-supervised model warm-started from a
    supervised checkpoint), of the same shape. A leading ``module.`` (DDP) is ignored.

    Args:
        model_state: The model's ``state_dict()``.
        checkpoint_state: The checkpoint's ``state_dict``.

    Returns:
        ``(missing, wrong_shape)``: names absent from the checkpoint, and ``name: checkpoint shape vs model
        shape`` descriptions.
    """
    shapes: Dict[str, torch.Size] = {
        key[len('module.'):] if key.startswith('module.') else key: torch.as_tensor(value).shape
        for key, value in checkpoint_state.items()
    }
    missing, wrong_shape = [], []
    for key, value in model_state.items():
        candidates = [key] + ([key.split('.', 1)[1]] if '.' in key else [])
        found = [name for name in candidates if name in shapes]
        if not found:
            missing.append(key)
        elif all(shapes[name] != value.shape for name in found):
            wrong_shape.append(f'{key}: {tuple(shapes[found[0]])} in the checkpoint vs {tuple(value.shape)}')
    return missing, wrong_shape


@HOOKS.register_module()
class CheckpointCompatibilityHook(Hook):
    """Raise before loading a ``load_from`` / resume checkpoint that leaves model entries unfilled.

    Args:
        max_listed: How many offending entries the error lists.
    """

    priority = 'VERY_HIGH'

    def __init__(self, max_listed: int = 8) -> None:
        self.max_listed = max_listed

    def after_load_checkpoint(self, runner, checkpoint: dict) -> None:
        model = runner.model.module if is_model_wrapper(runner.model) else runner.model
        missing, wrong_shape = checkpoint_mismatches(model.state_dict(), checkpoint.get('state_dict', checkpoint))
        if not missing and not wrong_shape:
            return
        source = getattr(runner, '_load_from', None) or 'the checkpoint being loaded'
        problems = []
        if missing:
            problems.append(f'{len(missing)} model entries are not in it (e.g. {missing[:self.max_listed]})')
        if wrong_shape:
            problems.append(f'{len(wrong_shape)} have other shapes (e.g. {wrong_shape[:self.max_listed]})')
        raise ValueError(f'{source} does not fit {type(model).__name__}: {"; ".join(problems)}. Was it '
                         'trained with another config (view transformer, backbone, channels)?')
