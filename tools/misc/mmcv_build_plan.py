"""Which mmcv 2.1.0 wheel tools/setup_env.sh needs on this machine, and where its cache lives.

mmcv 2.1.0 ships only as source; its compiled ops are CPU-only or CUDA depending on how it was built, and a
CPU-only build on a GPU machine silently runs the BEVFormer view transformer's deformable attention on the
slow PyTorch path (or fails for ops without one). The wheel cache is therefore keyed by torch version, torch
build (CPU or CUDA version), the ops flavour, Python and architecture:

    torch CPU build                                  -> ``cpu``          (CPU ops)
    torch CUDA build + nvcc                          -> ``cu128``        (CUDA ops, FORCE_CUDA=1)
    torch CUDA build, no nvcc, no GPU (e.g. CI)      -> ``cu128-cpuops`` (CPU ops)
    torch CUDA build, no nvcc, a GPU                 -> refused: CUDA ops cannot be built, CPU ops would be wrong

Run by tools/setup_env.sh with the venv's Python (torch installed); prints ``key=value`` lines. With
``--verify FLAVOUR`` it checks instead that the installed mmcv has the ops that flavour promises.
"""
import argparse
import os
import os.path as osp
import platform
import shutil
import sys
from typing import Dict, Optional

MMCV_VERSION = '2.1.0'


class PlanError(RuntimeError):
    """The machine cannot get a correct mmcv build; the message says what to install."""


def find_nvcc() -> Optional[str]:
    """``nvcc`` on PATH, else under ``$CUDA_HOME`` / ``$CUDA_PATH``, else None."""
    found = shutil.which('nvcc')
    if found:
        return found
    for variable in ('CUDA_HOME', 'CUDA_PATH'):
        root = os.environ.get(variable)
        if root and os.access(osp.join(root, 'bin', 'nvcc'), os.X_OK):
            return osp.join(root, 'bin', 'nvcc')
    return None


def build_plan(torch_version: str, torch_cuda: Optional[str], cuda_available: bool, nvcc: Optional[str],
               python_tag: str, machine: str, cache_root: str) -> Dict[str, str]:
    """Decide the flavour, the FORCE_CUDA setting and the cache folders.

    Args:
        torch_version: ``torch.__version__`` without the local part, e.g. ``2.13.0``.
        torch_cuda: ``torch.version.cuda`` (``'12.8'``) or None for a CPU build of torch.
        cuda_available: ``torch.cuda.is_available()``.
        nvcc: Path of nvcc, or None.
        python_tag: e.g. ``cp311``.
        machine: e.g. ``x86_64``.
        cache_root: ``$SEMIBEVSEG_CACHE`` (default ``~/.cache/semibevseg``).

    Returns:
        ``flavour``, ``force_cuda`` (``'1'`` / ``'0'``), ``cuda_ops`` (``'1'`` / ``'0'``), ``cache_dir`` and
        ``legacy_dir`` (the un-keyed cache of earlier set-ups, reusable only for a CPU build of torch; ``''``
        otherwise).

    Raises:
        PlanError: a CUDA torch on a machine with a GPU but without nvcc.
    """
    if torch_cuda is None:
        flavour, force_cuda = 'cpu', False
    else:
        cuda_tag = 'cu' + torch_cuda.replace('.', '')
        if nvcc is not None:
            flavour, force_cuda = cuda_tag, True
        elif cuda_available:
            raise PlanError(
                f'torch {torch_version} is a CUDA {torch_cuda} build and this machine has a GPU, but nvcc is not '
                f'on PATH (nor under CUDA_HOME): mmcv {MMCV_VERSION} would compile CPU-only ops, and the BEVFormer '
                f'view transformer needs its CUDA deformable attention here. Install the CUDA {torch_cuda} toolkit '
                '(nvcc) or set CUDA_HOME, then run tools/setup_env.sh again; or install a CPU build of torch')
        else:
            flavour, force_cuda = f'{cuda_tag}-cpuops', False
    wheels = osp.join(cache_root, 'wheels')
    stem = f'mmcv-{MMCV_VERSION}-torch{torch_version}'
    return dict(
        flavour=flavour,
        force_cuda='1' if force_cuda else '0',
        cuda_ops='1' if force_cuda else '0',
        cache_dir=osp.join(wheels, f'{stem}-{flavour}-{python_tag}-{machine}'),
        legacy_dir=osp.join(wheels, f'{stem}-{python_tag}-{machine}') if flavour == 'cpu' else '')


def verify_installed(cuda_ops: bool) -> None:
    """Check the installed mmcv's compiled ops.

    Raises:
        PlanError: the ops are missing, or CPU-only where CUDA ops were promised.
    """
    try:
        from mmcv.ops import get_compiling_cuda_version
    except ImportError as error:
        raise PlanError(f'mmcv is installed without its compiled ops ({error})') from error
    compiled_with = get_compiling_cuda_version()
    if cuda_ops and compiled_with == 'not available':
        raise PlanError('the installed mmcv wheel has CPU-only ops on a CUDA machine; delete its cache folder '
                        '(printed above) and run tools/setup_env.sh again')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument(
        '--cache-root', default=os.environ.get('SEMIBEVSEG_CACHE', osp.expanduser('~/.cache/semibevseg')))
    parser.add_argument('--verify', choices=['0', '1'], help='check the installed mmcv (1: CUDA ops expected)')
    args = parser.parse_args(argv)
    try:
        if args.verify is not None:
            verify_installed(args.verify == '1')
            return 0
        import torch
        plan = build_plan(
            torch.__version__.split('+')[0], torch.version.cuda, torch.cuda.is_available(), find_nvcc(),
            f'cp{sys.version_info.major}{sys.version_info.minor}', platform.machine(), args.cache_root)
    except PlanError as error:
        print(f'[setup] refused: {error}', file=sys.stderr)
        return 1
    for key, value in plan.items():
        print(f'{key}={value}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
