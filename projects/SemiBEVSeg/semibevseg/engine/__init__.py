from .checkpoint_safety import (checkpoint_safe_globals, history_buffer_getattr,
                                register_checkpoint_safe_globals)
from .config_loading import load_config
from .launch import configure_launch
from .non_finite_loss_guard import (NON_FINITE_POLICIES, NonFiniteLossError, NonFiniteLossGuardMixin,
                                    non_finite_terms)

__all__ = ['checkpoint_safe_globals', 'history_buffer_getattr', 'register_checkpoint_safe_globals',
           'load_config', 'configure_launch', 'NON_FINITE_POLICIES', 'NonFiniteLossError',
           'NonFiniteLossGuardMixin', 'non_finite_terms']
