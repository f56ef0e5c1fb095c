"""Config switch for what a NaN / Inf loss term does: stop training (default) or skip the step."""
from mmdet3d.registry import HOOKS
from mmengine.hooks import Hook
from mmengine.model import is_model_wrapper

from .non_finite_loss_guard import NON_FINITE_POLICIES, NonFiniteLossGuardMixin


@HOOKS.register_module()
class NonFiniteLossHook(Hook):
    """Set the model's :class:`NonFiniteLossGuardMixin` policy before training.

    Args:
        policy: ``'stop'`` raises ``NonFiniteLossError`` naming the terms and the iteration, leaving weights,
            teacher and checkpoints untouched; ``'skip'`` drops the step and counts it
            (``--cfg-options default_hooks.non_finite_loss.policy=skip``).
    """

    priority = 'VERY_HIGH'

    def __init__(self, policy: str = 'stop') -> None:
        if policy not in NON_FINITE_POLICIES:
            raise ValueError(f'NonFiniteLossHook.policy must be one of {NON_FINITE_POLICIES}, got {policy!r}')
        self.policy = policy

    def before_train(self, runner) -> None:
        model = runner.model.module if is_model_wrapper(runner.model) else runner.model
        if not isinstance(model, NonFiniteLossGuardMixin):
            raise TypeError(f'{type(model).__name__} does not check its loss terms; derive it from '
                            'NonFiniteLossGuardMixin or remove default_hooks.non_finite_loss')
        model.non_finite_loss = self.policy
