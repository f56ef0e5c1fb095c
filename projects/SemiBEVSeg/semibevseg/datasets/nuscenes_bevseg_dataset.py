"""Monocular BEV segmentation samples (one camera image + its BEV label) from converted nuScenes infos."""
import json
import logging
import os
import os.path as osp
import time
from typing import Any, Dict, List, Optional

import numpy as np
import torch
from mmdet3d.registry import DATASETS
from mmengine.dataset import BaseDataset
from mmengine.logging import print_log

from ..structures import BEV_CLASSES, BEVGrid
from .bev_palette import BEV_PALETTE
from .info_files import LABEL_STAMP_NAME, load_info_file

# Slots of the shared progress tables: 0 for the main process, 1 + worker id for a data-loader worker.
MAX_LOADER_SLOTS = 257
_REQUIRED_FIELDS = ('sample_data_token', 'sample_token', 'scene_name', 'keyframe_index', 'camera', 'img_path',
                    'img_width', 'img_height', 'cam2img')


@DATASETS.register_module()
class NuScenesBEVSegDataset(BaseDataset):
    """Every camera keyframe of a converted info file as an independent monocular sample.

    Info files come from ``tools/create_data.py`` (and ``tools/misc/split_labeled.py``) in the format
    of ``docs/architecture.md``. Loading refuses an info file that does not fit the labels on disk: a
    class list or BEV grid other than this dataset's, a labeled sample without a label file, or labels
    converted with another protocol or grid than the info file claims. An unlabeled dataset
    (``with_label=False``) never opens, checks or passes on a label path.

    Args:
        ann_file: Info file, relative to ``data_root`` unless absolute.
        data_root: nuScenes dataroot; image and label paths in the info file are relative to it.
        with_label: Whether samples carry BEV labels (``is_labeled``) for ``LoadBEVLabel``.
        bev_grid: ``BEVGrid`` keyword arguments the labels must have been rendered on.
        check_label_files: Check at load time that every label file exists (one ``stat`` each).
        data_prefix: Optional sub-folders ``img`` / ``label`` joined between data_root and paths.
        skip_unreadable: During training, replace a sample whose image or label cannot be read by another
            one (mmengine's refetch) instead of stopping, and log each skip with the running count. Off by
            default: a broken file stops the run with its name. Never applies in ``test_mode``, where every
            sample must be evaluated. :attr:`num_skipped` counts the skips of every data-loader worker.
        **kwargs: Passed to :class:`mmengine.dataset.BaseDataset` (pipeline, test_mode, indices, ...).
    """

    METAINFO = dict(classes=BEV_CLASSES, palette=BEV_PALETTE)

    def __init__(self,
                 ann_file: str,
                 data_root: str = '',
                 with_label: bool = True,
                 bev_grid: Optional[Dict[str, float]] = None,
                 check_label_files: bool = True,
                 data_prefix: Optional[Dict[str, str]] = None,
                 skip_unreadable: bool = False,
                 **kwargs: Any) -> None:
        self.with_label = with_label
        self.skip_unreadable = skip_unreadable
        # Shared memory (made before the workers fork, so every worker writes into the same tables; each
        # writes only its own row): skips per worker, and per worker the last sample it started loading as
        # (monotonic ns, index, pid), which names the sample when a worker is killed (DataLoaderFaultHook).
        self._skips_per_slot = torch.zeros(MAX_LOADER_SLOTS, dtype=torch.int64).share_memory_()
        self._progress_per_slot = torch.full((MAX_LOADER_SLOTS, 3), -1, dtype=torch.int64).share_memory_()
        self.bev_grid = BEVGrid(**(bev_grid or {}))
        self.check_label_files = check_label_files
        super().__init__(
            ann_file=ann_file, data_root=data_root, data_prefix=dict(img='', label='', **(data_prefix or {})), **kwargs)

    def load_data_list(self) -> List[dict]:
        """Read and validate the info file, then parse every item."""
        info = load_info_file(self.ann_file)
        metainfo = info['metainfo']
        self._check_metainfo(metainfo)
        for key, value in metainfo.items():
            if key not in ('classes', 'palette'):
                self._metainfo[key] = value
        data_list = [self.parse_data_info(item, index) for index, item in enumerate(info['data_list'])]
        if not data_list:
            raise ValueError(f'info file {self.ann_file} lists no samples (its data_list is empty)')
        if self.with_label and self.check_label_files:
            self._check_labels_on_disk(data_list, metainfo)
        return data_list

    def _check_metainfo(self, metainfo: dict) -> None:
        classes = tuple(metainfo.get('classes', ()))
        if classes != tuple(self._metainfo['classes']):
            raise ValueError(f'info file {self.ann_file} has classes {list(classes)}, expected '
                             f'{list(self._metainfo["classes"])}')
        grid = metainfo.get('bev_grid')
        if grid is None or {k: float(v) for k, v in grid.items()} != self.bev_grid.to_dict():
            raise ValueError(f'info file {self.ann_file} has bev_grid {grid}, but the dataset expects '
                             f'{self.bev_grid.to_dict()} (set bev_grid in the dataset config)')
        if self.with_label and metainfo.get('subset') == 'unlabeled':
            raise ValueError(f'info file {self.ann_file} is an unlabeled split; load it with with_label=False')

    def parse_data_info(self, raw_data_info: dict, index: int = 0) -> dict:
        """One info item -> the pipeline's input dict (absolute paths, K as a 3 x 3 float64 matrix)."""
        missing = [field for field in _REQUIRED_FIELDS if field not in raw_data_info]
        if self.with_label and 'label_path' not in raw_data_info:
            missing.append('label_path')
        if missing:
            raise ValueError(f'info file {self.ann_file}: data_list[{index}] lacks {missing}')
        cam2img = np.array(raw_data_info['cam2img'], dtype=np.float64)
        if cam2img.shape != (3, 3):
            raise ValueError(f'info file {self.ann_file}: data_list[{index}].cam2img must be 3 x 3, got '
                             f'shape {cam2img.shape}')
        sample = dict(
            img_path=osp.join(self.data_prefix['img'], raw_data_info['img_path']),
            img_width=int(raw_data_info['img_width']),
            img_height=int(raw_data_info['img_height']),
            cam2img=cam2img,
            sample_data_token=raw_data_info['sample_data_token'],
            sample_token=raw_data_info['sample_token'],
            scene_name=raw_data_info['scene_name'],
            keyframe_index=int(raw_data_info['keyframe_index']),
            camera=raw_data_info['camera'],
            is_labeled=self.with_label)
        if self.with_label:
            sample['label_path'] = osp.join(self.data_prefix['label'], raw_data_info['label_path'])
        return sample

    def _check_labels_on_disk(self, data_list: List[dict], metainfo: dict) -> None:
        missing = [sample['label_path'] for sample in data_list if not osp.isfile(sample['label_path'])]
        if missing:
            raise FileNotFoundError(f'info file {self.ann_file} names {len(missing)} label files that do '
                                    f'not exist, e.g. {missing[0]}; run tools/create_data.py again')
        for label_dir in sorted({osp.dirname(sample['label_path']) for sample in data_list}):
            stamp_path = osp.join(label_dir, LABEL_STAMP_NAME)
            if not osp.isfile(stamp_path):
                raise FileNotFoundError(f'{stamp_path} not found: the labels in {label_dir} were not written by '
                                        f'tools/create_data.py')
            with open(stamp_path) as stream:
                stamp = json.load(stream)
            expected = dict(
                label_protocol=metainfo.get('label_protocol'),
                bev_grid=self.bev_grid.to_dict(),
                classes=list(self._metainfo['classes']))
            found = dict(
                label_protocol=stamp.get('label_protocol'),
                bev_grid={
                    k: float(v)
                    for k, v in stamp.get('bev_grid', {}).items()
                },
                classes=list(stamp.get('classes', ())))
            if found != expected:
                raise ValueError(f'labels in {label_dir} ({stamp_path}: {found}) do not match info file '
                                 f'{self.ann_file} ({expected})')

    @property
    def num_skipped(self) -> int:
        """Samples skipped as unreadable so far, summed over this process and all its data-loader workers."""
        return int(self._skips_per_slot.sum())

    @staticmethod
    def _loader_slot() -> int:
        worker = torch.utils.data.get_worker_info()
        return 0 if worker is None else min(worker.id + 1, MAX_LOADER_SLOTS - 1)

    def last_loaded_by(self, pid: int) -> Optional[dict]:
        """The last sample the process ``pid`` started loading from this dataset, or None.

        Returns:
            ``dict(worker, index, loaded_at_ns, sample_data_token, img_path, ann_file)``; ``worker`` is the
            data-loader worker id (None for the main process).
        """
        rows = (self._progress_per_slot[:, 2] == pid).nonzero().flatten().tolist()
        if not rows:
            return None
        slot = rows[0]
        loaded_at, index = int(self._progress_per_slot[slot, 0]), int(self._progress_per_slot[slot, 1])
        info = self.get_data_info(index)
        return dict(
            worker=slot - 1 if slot else None,
            index=index,
            loaded_at_ns=loaded_at,
            sample_data_token=info.get('sample_data_token'),
            img_path=info.get('img_path'),
            ann_file=self.ann_file)

    def prepare_data(self, idx: int) -> Optional[dict]:
        """Run the pipeline on sample ``idx``; with ``skip_unreadable`` an unreadable file yields ``None``."""
        slot = self._loader_slot()
        self._progress_per_slot[slot] = torch.tensor([time.monotonic_ns(), idx, os.getpid()])
        if not self.skip_unreadable or self.test_mode:
            return super().prepare_data(idx)
        try:
            return super().prepare_data(idx)
        except (OSError, ValueError) as error:
            self._skips_per_slot[slot] += 1
            print_log(
                f'skipped unreadable sample {idx} of {self.ann_file} ({int(self._skips_per_slot[slot])} '
                f'skipped so far by this data worker, {self.num_skipped} by all workers): {error}',
                logger='current',
                level=logging.WARNING)
            return None
