"""A training step that never applies a NaN or Inf loss to the weights (and so never to the EMA teacher)."""
from typing import Dict, List, Mapping, Union

import torch
from mmengine.logging import MessageHub, print_log
from mmengine.optim import OptimWrapper

NON_FINITE_POLICIES = ('stop', 'skip')


class NonFiniteLossError(RuntimeError):
    """Raised when a loss term is NaN or Inf under the ``'stop'`` policy."""


def non_finite_terms(log_vars: Mapping[str, torch.Tensor]) -> List[str]:
    """Names of the loss terms that hold a NaN or an Inf; the total ``loss`` only when no term does."""
    bad = [
        name for name, value in log_vars.items()
        if isinstance(value, torch.Tensor) and not bool(torch.isfinite(value).all())
    ]
    return [name for name in bad if name != 'loss'] or bad


class NonFiniteLossGuardMixin:
    """``train_step`` for an mmengine ``BaseModel`` that checks every loss term before the backward pass.

    mmengine's ``CheckInvalidLossHook`` looks at the total loss only after the optimizer has stepped, when
    the NaN has already reached the weights and, through ``MeanTeacherHook``, the teacher. Here the check
    runs before ``update_params``:

    - ``'stop'``: raise :class:`NonFiniteLossError` naming the terms and the iteration. Nothing of the
      step was applied, so the weights, the teacher and every checkpoint written so far are the last good
      ones.
    - ``'skip'``: drop the step, log a warning and count it in the message hub
      (``train/skipped_non_finite_steps``, reported with the other training logs).

    The policy is :attr:`non_finite_loss`, ``'stop'`` unless ``NonFiniteLossHook(policy=...)`` (in the
    default runtime's hooks) sets it from the config.
    """

    non_finite_loss: str = 'stop'

    def train_step(self, data: Union[dict, tuple, list], optim_wrapper: OptimWrapper) -> Dict[str, torch.Tensor]:
        with optim_wrapper.optim_context(self):
            data = self.data_preprocessor(data, True)
            losses = self._run_forward(data, mode='loss')
        parsed_loss, log_vars = self.parse_losses(losses)
        bad_terms = non_finite_terms(log_vars)
        if not bad_terms:
            optim_wrapper.update_params(parsed_loss)
            return log_vars
        message_hub = MessageHub.get_current_instance()
        iteration = message_hub.get_info('iter', 0) + 1
        message = f'non-finite loss term(s) {bad_terms} at iteration {iteration}'
        if self.non_finite_loss == 'stop':
            raise NonFiniteLossError(
                f'{message}: training stopped before the optimizer step, so the weights, the teacher and '
                f'the checkpoints written so far are unchanged (--cfg-options '
                f'default_hooks.non_finite_loss.policy=skip skips such steps)')
        skipped = message_hub.get_info('skipped_non_finite_steps', 0) + 1
        message_hub.update_info('skipped_non_finite_steps', skipped)
        print_log(f'{message}: step skipped ({skipped} so far)', logger='current', level=30)
        finite = {
            name: value
            for name, value in log_vars.items()
            if isinstance(value, torch.Tensor) and bool(torch.isfinite(value).all())
        }
        finite['skipped_non_finite_steps'] = torch.tensor(float(skipped))
        return finite
