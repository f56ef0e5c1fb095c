from .view_transformers import *  # noqa: F401,F403
