from .checkpoint_safety import (checkpoint_safe_globals, history_buffer_getattr,
                                register_checkpoint_safe_globals)
from .checkpoint_compatibility_hook import CheckpointCompatibilityHook, checkpoint_mismatches
from .config_loading import load_config
from .ema_warmup_mean_teacher_hook import EMAWarmupMeanTeacherHook
from .mixed_precision_optim_wrapper import (PRECISIONS, MixedPrecisionOptimWrapper, cpu_bfloat16_support,
                                             resolve_precision)
from .launch import add_launch_arguments, configure_launch, load_tool_config
from .non_finite_loss_hook import NonFiniteLossHook
from .non_finite_loss_guard import (NON_FINITE_POLICIES, NonFiniteLossError, NonFiniteLossGuardMixin,
                                    non_finite_terms)

__all__ = ['CheckpointCompatibilityHook', 'EMAWarmupMeanTeacherHook', 'checkpoint_mismatches', 'checkpoint_safe_globals', 'history_buffer_getattr', 'register_checkpoint_safe_globals',
           'load_config', 'MixedPrecisionOptimWrapper', 'PRECISIONS', 'cpu_bfloat16_support', 'resolve_precision', 'add_launch_arguments', 'configure_launch', 'load_tool_config', 'NON_FINITE_POLICIES', 'NonFiniteLossError',
           'NonFiniteLossGuardMixin', 'NonFiniteLossHook', 'non_finite_terms']
