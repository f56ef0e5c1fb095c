"""SemiBEVSeg: semi-supervised monocular BEV semantic segmentation (OpenMMLab plugin).

Importing the package registers every component into mmdet3d's registries and allow-lists the objects
mmengine stores in checkpoints (see :mod:`.engine.checkpoint_safety`).
"""
from .datasets import *  # noqa: F401,F403
from .engine import *  # noqa: F401,F403
from .engine import register_checkpoint_safe_globals
from .evaluation import *  # noqa: F401,F403
from .models import *  # noqa: F401,F403
from .structures import *  # noqa: F401,F403
from .visualization import *  # noqa: F401,F403

register_checkpoint_safe_globals()
