"""Find the checkpoint ``--resume`` should continue from, stepping over truncated or corrupt ones.

mmengine resumes from the file named in ``<work_dir>/last_checkpoint`` and fails on a damaged one. Here
every candidate is checked before it is used: the zip records' CRCs (a torch checkpoint is a zip file; a
truncated file has no central directory, a flipped byte fails its record's CRC, which ``torch.load`` does
not check) and the unpickled structure (a dict with ``state_dict`` and ``meta``). Damaged files are named
in a warning and never deleted: once an older checkpoint is chosen, each damaged one newer than it is
renamed to ``<name>.unreadable`` (by the first process of a distributed launch only), so the resumed run
does not overwrite it when it saves that iteration again and the next ``--resume`` does not try it again.
"""
import logging
import os
import os.path as osp
import re
import zipfile
from typing import List, Optional, Tuple

import torch
from mmengine.logging import print_log

from .atomic_checkpoint_hook import LAST_CHECKPOINT_NAME

_STEP = re.compile(r'(\d+)\.pth$')


class NoReadableCheckpointError(RuntimeError):
    """A work dir holds checkpoints but none of them can be resumed from.

    Attributes:
        problems: ``(path, reason)`` for every file tried, newest first.
    """

    def __init__(self, work_dir: str, problems: List[Tuple[str, str]]) -> None:
        tried = '; '.join(f'{path}: {reason}' for path, reason in problems)
        super().__init__(f'--resume: no readable checkpoint in {work_dir}; tried {len(problems)} file(s): {tried}')
        self.problems = problems


def checkpoint_problem(path: str) -> Optional[str]:
    """Why ``path`` cannot be resumed from, or None when it can (reads the whole file once)."""
    try:
        if not zipfile.is_zipfile(path):
            return 'not a torch zip checkpoint (truncated or overwritten?)'
        with zipfile.ZipFile(path) as archive:
            bad_record = archive.testzip()
        if bad_record is not None:
            return f'record {bad_record!r} fails its CRC check (corrupt)'
        checkpoint = torch.load(path, map_location='cpu', mmap=True)
    except Exception as error:  # zipfile, torch and pickle raise a variety of types for damaged files
        return f'{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ""}'.rstrip(': ')
    if not isinstance(checkpoint, dict) or 'state_dict' not in checkpoint or 'meta' not in checkpoint:
        return 'not an mmengine checkpoint (no state_dict / meta)'
    return None


def checkpoint_candidates(work_dir: str) -> Tuple[List[str], Optional[str]]:
    """Checkpoints to try, newest first: the one ``last_checkpoint`` names, then ``*.pth`` by step and time.

    Returns:
        ``(paths, problem with last_checkpoint itself or None)``.
    """
    paths = sorted((osp.join(work_dir, name)
                    for name in os.listdir(work_dir) if name.endswith('.pth') and osp.isfile(osp.join(work_dir, name))),
                   key=lambda path: (int(_STEP.search(path).group(1))
                                     if _STEP.search(path) else -1, osp.getmtime(path)),
                   reverse=True)
    marker, marker_problem = osp.join(work_dir, LAST_CHECKPOINT_NAME), None
    if osp.isfile(marker):
        with open(marker, errors='replace') as stream:
            named = stream.read().strip()
        if named and osp.isfile(named):
            absolute = [osp.abspath(path) for path in paths]
            if osp.abspath(named) in absolute:
                paths.pop(absolute.index(osp.abspath(named)))
            paths.insert(0, named)
        else:
            marker_problem = f'{marker} names {named!r}, which does not exist'
    return paths, marker_problem


def _launch_rank() -> int:
    """This process's rank from the launcher's environment, before any process group exists."""
    return int(os.environ.get('RANK', os.environ.get('SLURM_PROCID', '0')))


def keep_aside(path: str) -> str:
    """Rename a damaged checkpoint to ``<path>.unreadable`` (``.unreadable.<n>`` if taken); the new path."""
    target, index = f'{path}.unreadable', 1
    while osp.exists(target):
        target, index = f'{path}.unreadable.{index}', index + 1
    os.replace(path, target)
    return target


def find_resumable_checkpoint(work_dir: str) -> Optional[str]:
    """The newest readable checkpoint of ``work_dir``; warn naming every damaged one stepped over.

    Damaged checkpoints newer than the one returned are kept as ``<name>.unreadable`` (see the module).

    Returns:
        Its path, or None when ``work_dir`` holds no checkpoint at all (training starts from scratch).

    Raises:
        NoReadableCheckpointError: Checkpoints exist but none is readable; names each with its problem.
    """
    if not osp.isdir(work_dir):
        return None
    paths, marker_problem = checkpoint_candidates(work_dir)
    if marker_problem is not None:
        print_log(
            f'--resume: {marker_problem}; looking for the newest readable checkpoint',
            logger='current',
            level=logging.WARNING)
    problems: List[Tuple[str, str]] = []
    for path in paths:
        problem = checkpoint_problem(path)
        if problem is None:
            if problems:
                kept = [keep_aside(bad) if _launch_rank() == 0 and osp.exists(bad) else bad for bad, _ in problems]
                print_log(
                    f'--resume: resuming from {path}, the newest readable checkpoint; the unreadable '
                    f'one(s) are kept as {kept}',
                    logger='current',
                    level=logging.WARNING)
            return path
        problems.append((path, problem))
        print_log(
            f'--resume: checkpoint {path} is unreadable ({problem}); trying an older one',
            logger='current',
            level=logging.WARNING)
    if problems:
        raise NoReadableCheckpointError(work_dir, problems)
    return None
