"""Labeled / unlabeled subsets of a train info file (Semi-BEVseg protocol)."""
import math
import os.path as osp
from typing import Dict, List, Sequence

from ...fileio import write_json_atomic
from ..info_files import load_info_file

KEYFRAMES_PER_SCENE = 40  # nuScenes scenes hold ~40 keyframes (20 s at 2 Hz)


def label_ratio_name(ratio: float) -> str:
    """``%.3f`` without trailing zeros: 0.025 -> '0.025', 0.1 -> '0.1', 1.0 -> '1'."""
    return ('%.3f' % ratio).rstrip('0').rstrip('.')


def labeled_keyframes(ratio: float) -> int:
    """``int(ratio * 40)``; the epsilon keeps e.g. 0.7 * 40 = 27.999... from losing a keyframe."""
    if not 0 < ratio <= 1:
        raise ValueError(f'label ratio must lie in (0, 1], got {ratio}')
    return int(math.floor(ratio * KEYFRAMES_PER_SCENE + 1e-9))


def split_labeled(info_path: str, ratios: Sequence[float], out_dir: str = None) -> Dict[str, Dict[str, str]]:
    """Write per ratio ``semibevseg_infos_train_{labeled,unlabeled}-<p>.json`` next to ``info_path``.

    Labeled: every camera of the first ``int(p * 40)`` keyframes of each scene (ratio 1: every
    keyframe); unlabeled: the rest, without label paths. Deterministic, disjoint and covering.

    Returns:
        ``{ratio name: {'labeled': path, 'unlabeled': path, ...counts}}``.
    """
    for ratio in ratios:
        labeled_keyframes(ratio)  # refuse every bad ratio before writing anything
    info = load_info_file(info_path)
    if info['metainfo'].get('split') != 'train' or 'subset' in info['metainfo']:
        raise ValueError(f'{info_path} is not a train info file written by tools/create_data.py (metainfo split='
                         f'{info["metainfo"].get("split")!r}, subset={info["metainfo"].get("subset")!r})')
    out_dir = out_dir or osp.dirname(osp.abspath(info_path))
    written = {}
    for ratio in ratios:
        name = label_ratio_name(ratio)
        limit = labeled_keyframes(ratio) if ratio < 1 else math.inf
        labeled: List[dict] = []
        unlabeled: List[dict] = []
        for item in info['data_list']:
            if item['keyframe_index'] < limit:
                labeled.append(item)
            else:
                unlabeled.append({key: value for key, value in item.items() if key != 'label_path'})
        paths = {}
        for subset, items in (('labeled', labeled), ('unlabeled', unlabeled)):
            paths[subset] = osp.join(out_dir, f'semibevseg_infos_train_{subset}-{name}.json')
            metainfo = dict(info['metainfo'], label_ratio=float(ratio), subset=subset)
            write_json_atomic(paths[subset], dict(metainfo=metainfo, data_list=items))
        written[name] = dict(paths, num_labeled=len(labeled), num_unlabeled=len(unlabeled))
    return written
