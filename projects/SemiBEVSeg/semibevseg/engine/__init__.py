from .atomic_checkpoint_hook import LAST_CHECKPOINT_NAME, AtomicCheckpointHook
from .atomic_local_backend import ATOMIC_LOCAL_BACKEND, AtomicLocalBackend
from .checkpoint_compatibility_hook import CheckpointCompatibilityHook, checkpoint_mismatches
from .checkpoint_fallback import (NoReadableCheckpointError, checkpoint_candidates, checkpoint_problem,
                                  find_resumable_checkpoint)
from .checkpoint_safety import checkpoint_safe_globals, history_buffer_getattr, register_checkpoint_safe_globals
from .config_loading import load_config
from .data_loader_fault_hook import DataLoaderFaultHook, bev_datasets, describe_dead_workers
from .ema_warmup_mean_teacher_hook import EMAWarmupMeanTeacherHook
from .launch import add_launch_arguments, configure_launch, distributed_process_group_closed_at_exit, load_tool_config
from .mixed_precision_optim_wrapper import (PRECISIONS, MixedPrecisionOptimWrapper, cpu_bfloat16_support,
                                            resolve_precision)
from .non_finite_loss_guard import NON_FINITE_POLICIES, NonFiniteLossError, NonFiniteLossGuardMixin, non_finite_terms
from .non_finite_loss_hook import NonFiniteLossHook
from .preemption_hook import PREEMPTED_EXIT_STATUS, PreemptionHook, TrainingPreempted

__all__ = [
    'ATOMIC_LOCAL_BACKEND', 'AtomicLocalBackend', 'LAST_CHECKPOINT_NAME', 'AtomicCheckpointHook',
    'NoReadableCheckpointError', 'checkpoint_candidates', 'checkpoint_problem', 'find_resumable_checkpoint',
    'DataLoaderFaultHook', 'bev_datasets', 'describe_dead_workers', 'PREEMPTED_EXIT_STATUS', 'PreemptionHook',
    'TrainingPreempted', 'CheckpointCompatibilityHook', 'EMAWarmupMeanTeacherHook', 'checkpoint_mismatches',
    'checkpoint_safe_globals', 'history_buffer_getattr', 'register_checkpoint_safe_globals', 'load_config',
    'MixedPrecisionOptimWrapper', 'PRECISIONS', 'cpu_bfloat16_support', 'resolve_precision', 'add_launch_arguments',
    'configure_launch', 'distributed_process_group_closed_at_exit', 'load_tool_config', 'NON_FINITE_POLICIES',
    'NonFiniteLossError', 'NonFiniteLossGuardMixin', 'NonFiniteLossHook', 'non_finite_terms'
]
