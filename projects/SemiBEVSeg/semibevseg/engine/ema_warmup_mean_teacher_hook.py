"""Mean-Teacher EMA with the reference's warm-up ramp: the early teacher is the running mean of the student."""
from typing import Optional

from mmdet3d.registry import HOOKS
from mmdet.engine.hooks import MeanTeacherHook
from mmengine.model import is_model_wrapper
from mmengine.runner import Runner


@HOOKS.register_module()
class EMAWarmupMeanTeacherHook(MeanTeacherHook):
    """``mmdet.MeanTeacherHook`` whose EMA decay ramps up as in Mean Teacher and Semi-BEVseg's code.

    After the ``t``-th update (``t = 1, 2, ...``) the teacher is

        teacher_t = alpha_t * teacher_{t-1} + (1 - alpha_t) * student_t,
        alpha_t = min(1 - 1 / (t + 1), max_decay),

    applied to every parameter and, unless ``skip_buffer``, to every floating-point buffer (BatchNorm
    running statistics; integer counters are left alone). ``mmdet``'s ``momentum`` is ``1 - alpha_t``. The
    teacher starts as a copy of the student (``teacher_0 = student_0``, done by the parent at iteration 0),
    so while ``alpha_t < max_decay``, i.e. for ``t < 1 / (1 - max_decay) - 1`` updates (999 at 0.999), it is
    the running mean ``(student_0 + ... + student_t) / (t + 1)``, and from then on an EMA of constant decay.
    A constant decay of 0.999 instead leaves ``0.999 ** t`` of the random initialisation in the teacher
    (82 % after 200 iterations).

    ``t`` is computed from ``runner.iter`` (``t = (runner.iter + 1) // interval`` after the iteration
    ``runner.iter``), not counted by the hook, so a run resumed at iteration ``n`` continues the ramp at
    ``t = n // interval + 1`` with no state of its own in the checkpoint.

    Args:
        max_decay: The ramp's ceiling ``alpha_max`` (reference and paper: 0.999).
        interval: Update the teacher every ``interval`` iterations; ``t`` counts updates.
        skip_buffer: Average the parameters only (``mmdet``'s default is ``True``); the default ``False``
            averages buffers too, as the reference does.
    """

    def __init__(self, max_decay: float = 0.999, interval: int = 1, skip_buffer: bool = False) -> None:
        if not 0.0 < max_decay < 1.0:
            raise ValueError(f'EMAWarmupMeanTeacherHook.max_decay must lie in (0, 1), got {max_decay}')
        if interval < 1:
            raise ValueError(f'EMAWarmupMeanTeacherHook.interval must be >= 1, got {interval}')
        # The parent's ``momentum`` is the floor of the ramp's momentum (reached at t >= 1 / (1 - max_decay) - 1).
        super().__init__(momentum=1.0 - max_decay, interval=interval, skip_buffer=skip_buffer)
        self.max_decay = max_decay

    def decay(self, num_updates: int) -> float:
        """The ramp ``alpha_t = min(1 - 1 / (t + 1), max_decay)`` for ``t = num_updates >= 1``."""
        if num_updates < 1:
            raise ValueError(f'the EMA ramp starts at update 1, got {num_updates}')
        return min(1.0 - 1.0 / (num_updates + 1), self.max_decay)

    def after_train_iter(self,
                         runner: Runner,
                         batch_idx: int,
                         data_batch: Optional[dict] = None,
                         outputs: Optional[dict] = None) -> None:
        """Update the teacher after every ``interval``-th iteration with the ramp's decay.

        ``runner.iter`` is the index of the iteration just run (0 for the first one), so after it
        ``(runner.iter + 1) // interval`` updates are due, this one included.
        """
        if (runner.iter + 1) % self.interval != 0:
            return
        model = runner.model.module if is_model_wrapper(runner.model) else runner.model
        decay = self.decay((runner.iter + 1) // self.interval)
        self.momentum_update(model, 1.0 - decay)
        runner.message_hub.update_scalar('train/ema_decay', decay)
