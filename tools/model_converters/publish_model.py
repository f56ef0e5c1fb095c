"""Prepare a checkpoint for release: weights and metadata only, the SHA-256 prefix in the file name (as mmdet).

A semi-supervised checkpoint holds two networks (``teacher.`` / ``student.`` for the Mean-Teacher family,
``network_1.`` / ``network_2.`` for CPS). By default the evaluated one (the teacher; CPS's ``network_1``) is
extracted with its prefix removed, so the result is a plain ``BEVSegmentor`` checkpoint that the sup-only
configs load (``load_from`` or ``tools/test.py``); ``--extract none`` keeps both.

Examples:
    python tools/model_converters/publish_model.py work_dirs/semi/iter_118200.pth release/semibevseg_r50_0.1.pth
        # -> release/semibevseg_r50_0.1-<sha256[:8]>.pth, the teacher as a BEVSegmentor
    python tools/model_converters/publish_model.py IN.pth OUT.pth --extract student
"""
import argparse
import hashlib
import io
import os.path as osp
import sys
from typing import Dict, Optional, Tuple

import torch

BRANCH_PAIRS = (('teacher', 'student'), ('network_1', 'network_2'))
BRANCHES = tuple(name for pair in BRANCH_PAIRS for name in pair)
# Training state a release does not need (mmengine's resume keys and hook bookkeeping).
META_DROP = ('hook_msgs', )


class PublishError(ValueError):
    """A checkpoint that cannot be published as asked; the message names the file and the keys."""


def detect_branches(state_dict: Dict[str, torch.Tensor]) -> Optional[Tuple[str, str]]:
    """The pair of network prefixes of a two-network checkpoint, or None for a single network."""
    prefixes = {key.split('.', 1)[0] for key in state_dict}
    for pair in BRANCH_PAIRS:
        if set(pair) <= prefixes:
            return pair
    return None


def extract_branch(state_dict: Dict[str, torch.Tensor], branch: str) -> Dict[str, torch.Tensor]:
    """The ``branch.`` entries with the prefix removed; entries of the other network are dropped.

    Entries outside every network (e.g. a data preprocessor's buffers) are kept as they are.

    Raises:
        PublishError: when no entry starts with ``branch.``.
    """
    prefix = f'{branch}.'
    extracted = {key[len(prefix):]: value for key, value in state_dict.items() if key.startswith(prefix)}
    if not extracted:
        raise PublishError(f'the checkpoint has no {prefix!r} entries (top-level names: '
                           f'{sorted({key.split(".", 1)[0] for key in state_dict})})')
    for key, value in state_dict.items():
        if key.split('.', 1)[0] not in BRANCHES and key not in extracted:
            extracted[key] = value
    return extracted


def publish(in_file: str, out_file: str, extract: str = 'auto') -> str:
    """Write the release checkpoint and return its final path ``<out stem>-<sha256[:8]>.pth``.

    Args:
        in_file: Checkpoint written by the Runner (``state_dict``, ``meta``, ``optimizer``, ...).
        out_file: Requested output name (``.pth``); the hash prefix is inserted before the suffix.
        extract: ``auto`` (the evaluated network of a two-network checkpoint), ``none``, or a network name
            (``teacher``, ``student``, ``network_1``, ``network_2``).

    Raises:
        FileNotFoundError: ``in_file`` does not exist.
        PublishError: a bad ``out_file`` name, a checkpoint without ``state_dict`` or without the network.
    """
    if not osp.isfile(in_file):
        raise FileNotFoundError(f'checkpoint not found: {in_file}')
    if not out_file.endswith('.pth'):
        raise PublishError(f'output {out_file!r} must end with .pth')
    import projects.SemiBEVSeg.semibevseg  # noqa: F401  (allow-lists what mmengine stores in checkpoints)
    from projects.SemiBEVSeg.semibevseg.fileio import write_bytes_atomic
    checkpoint = torch.load(in_file, map_location='cpu')
    if not isinstance(checkpoint, dict) or 'state_dict' not in checkpoint:
        found = sorted(checkpoint) if isinstance(checkpoint, dict) else type(checkpoint).__name__
        raise PublishError(f'{in_file} has no state_dict (found: {found})')
    state_dict = checkpoint['state_dict']
    meta = {key: value for key, value in dict(checkpoint.get('meta') or {}).items() if key not in META_DROP}
    branches = detect_branches(state_dict)
    if extract == 'auto':
        extract = branches[0] if branches else 'none'
    if extract != 'none':
        if extract not in BRANCHES:
            raise PublishError(f'--extract must be auto, none or one of {BRANCHES}, got {extract!r}')
        state_dict = extract_branch(state_dict, extract)
        meta['published_network'] = extract
        meta.pop('cfg', None)  # the two-network config no longer describes these weights
    meta['published_from'] = osp.basename(in_file)
    release = dict(state_dict=state_dict, meta=meta)

    # Serialised in memory first: the file name carries the hash of the bytes.
    buffer = io.BytesIO()
    torch.save(release, buffer)
    data = buffer.getvalue()
    final = f'{osp.splitext(osp.abspath(out_file))[0]}-{hashlib.sha256(data).hexdigest()[:8]}.pth'
    write_bytes_atomic(final, data)
    return final


def main(argv=None) -> str:
    parser = argparse.ArgumentParser(description='Strip a checkpoint for release and put its hash in the name')
    parser.add_argument('in_file', help='input checkpoint')
    parser.add_argument('out_file', help='output checkpoint (.pth); the SHA-256 prefix is added to the name')
    parser.add_argument(
        '--extract',
        default='auto',
        help="network of a two-network checkpoint to keep: auto (teacher / network_1), none, "
        'teacher, student, network_1, network_2')
    args = parser.parse_args(argv)
    try:
        final = publish(args.in_file, args.out_file, args.extract)
    except (FileNotFoundError, PublishError) as error:
        sys.exit(f'publish_model.py: error: {error}')
    print(final)
    return final


if __name__ == '__main__':
    main()
