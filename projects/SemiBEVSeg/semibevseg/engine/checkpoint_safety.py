"""Let mmengine checkpoints load under torch's ``weights_only`` default without opening code execution.

torch >= 2.6 loads with ``weights_only=True``; mmengine 0.10.7 calls ``torch.load`` without the argument,
so ``--resume`` and ``load_from`` fail on the few non-tensor objects mmengine itself stores (the message
hub's ``HistoryBuffer`` logs and their numpy arrays). Rather than turning the safety off, this module
allow-lists exactly those types. The pickle also calls ``builtins.getattr`` to fetch HistoryBuffer's
registered statistics methods; allowing ``getattr`` itself would let a checkpoint reach any attribute of
any allowed object, so it is mapped to :func:`history_buffer_getattr`, which only resolves those methods.
Anything else (an arbitrary class, ``os.system``, ...) is still refused by torch's unpickler.
"""
import _codecs
import collections
import pickle
from typing import Any, Callable, List, Tuple, Union

import numpy as np
import torch
from mmengine.logging import HistoryBuffer
from numpy.core import multiarray as numpy_multiarray


def history_buffer_getattr(owner: Any, name: str) -> Callable:
    """The only ``getattr`` a checkpoint may call: a statistics method of :class:`HistoryBuffer`.

    Args:
        owner: Object whose attribute the pickle asks for; must be the ``HistoryBuffer`` class.
        name: Attribute name; must be one of the registered statistics methods.

    Raises:
        pickle.UnpicklingError: For any other object or attribute.
    """
    if not HistoryBuffer._statistics_methods:
        HistoryBuffer()  # mmengine registers its default statistics when the first buffer is built
    allowed = HistoryBuffer._statistics_methods
    if owner is HistoryBuffer and name in allowed:
        return getattr(HistoryBuffer, name)
    raise pickle.UnpicklingError(
        f'checkpoint asks for getattr({owner!r}, {name!r}); only HistoryBuffer statistics methods '
        f'{sorted(allowed)} are allowed')


def _numpy_dtype_classes() -> List[type]:
    # numpy >= 1.25 pickles dtypes through their concrete classes (numpy.dtypes.Float64DType, ...).
    dtypes_module = getattr(np, 'dtypes', None)
    if dtypes_module is None:
        return []
    return [cls for cls in vars(dtypes_module).values() if isinstance(cls, type) and issubclass(cls, np.dtype)]


def checkpoint_safe_globals() -> List[Union[Callable, Tuple[Callable, str]]]:
    """The globals an mmengine checkpoint needs, in ``torch.serialization.add_safe_globals`` form."""
    return [
        collections.OrderedDict,
        HistoryBuffer,
        (history_buffer_getattr, 'builtins.getattr'),
        (numpy_multiarray._reconstruct, 'numpy.core.multiarray._reconstruct'),
        (numpy_multiarray.scalar, 'numpy.core.multiarray.scalar'),
        np.ndarray,
        np.dtype,
        *_numpy_dtype_classes(),
        _codecs.encode,
    ]


def register_checkpoint_safe_globals() -> None:
    """Allow-list :func:`checkpoint_safe_globals` for every later ``torch.load`` (idempotent)."""
    torch.serialization.add_safe_globals(checkpoint_safe_globals())
