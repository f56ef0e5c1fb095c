"""Data-loader faults in the log: a killed worker named with the sample it was loading, and the
``skip_unreadable`` count summed over all workers and ranks."""
import logging
import re
from typing import Iterator, List, Optional

import torch
from mmdet3d.registry import HOOKS
from mmengine.dist import all_reduce, is_distributed
from mmengine.hooks import Hook
from mmengine.logging import print_log

from ..datasets.nuscenes_bevseg_dataset import NuScenesBEVSegDataset

DEAD_WORKER_PREFIX = 'a data-loader worker died during training'
_PIDS = re.compile(r'pid\(?s?\)? ([\d, ]+)')


def bev_datasets(dataset: object) -> List[NuScenesBEVSegDataset]:
    """Every :class:`NuScenesBEVSegDataset` inside ``dataset`` (through Concat / Repeat / ClassBalanced wrappers)."""
    if isinstance(dataset, NuScenesBEVSegDataset):
        return [dataset]
    found: List[NuScenesBEVSegDataset] = []
    for child in getattr(dataset, 'datasets', None) or [getattr(dataset, 'dataset', None)]:
        if child is not None:
            found.extend(bev_datasets(child))
    return found


def describe_dead_workers(error: RuntimeError, datasets: List[NuScenesBEVSegDataset]) -> Optional[str]:
    """A message naming each dead worker of a data-loader ``error`` and the last sample it loaded, or None."""
    text = str(error)
    if text.startswith(DEAD_WORKER_PREFIX):
        return text  # already named by the hook's iterator
    if 'DataLoader worker' not in text:
        return None
    match = _PIDS.search(text)
    pids = [int(pid) for pid in re.findall(r'\d+', match.group(1))] if match else []
    parts = []
    for pid in pids:
        loads = [load for load in (dataset.last_loaded_by(pid) for dataset in datasets) if load is not None]
        if not loads:
            parts.append(f'worker with pid {pid} (no sample of a BEV dataset loaded yet)')
            continue
        last = max(loads, key=lambda load: load['loaded_at_ns'])
        parts.append(f'worker {last["worker"]} (pid {pid}), last sample it loaded: data_list[{last["index"]}] of '
                     f'{last["ann_file"]} (sample_data_token {last["sample_data_token"]}, image {last["img_path"]})')
    named = '; '.join(parts) if parts else 'the worker could not be identified'
    return (f'{DEAD_WORKER_PREFIX}: {named}. The usual causes are the kernel OOM killer '
            f'(check dmesg; lower num_workers or batch_size) or a crash inside a transform on that sample. '
            f'[{text.strip()}]')


class _NamingIterator:
    """Wraps mmengine's infinite data-loader iterator so that a dead worker's error names its last sample."""

    def __init__(self, iterator: Iterator, datasets: List[NuScenesBEVSegDataset]) -> None:
        self.iterator, self.datasets = iterator, datasets

    def __iter__(self) -> '_NamingIterator':
        return self

    def __next__(self):
        try:
            return next(self.iterator)
        except RuntimeError as error:
            message = describe_dead_workers(error, self.datasets)
            if message is None:
                raise
            raise RuntimeError(message) from error

    def __getattr__(self, name: str):
        return getattr(self.iterator, name)


@HOOKS.register_module()
class DataLoaderFaultHook(Hook):
    """Name a killed data-loader worker and its last sample; log the ``skip_unreadable`` total.

    torch already ends the run (no hang) when a worker dies, but names only its pid. This hook wraps the
    training loop's data iterator so the error names the worker id and the last sample it started loading
    (file, token). Every ``interval`` iterations it sums :attr:`NuScenesBEVSegDataset.num_skipped` (all
    workers of this rank) over the ranks and logs the total when it grows (``train/skipped_unreadable``).

    Args:
        interval: Iterations between two sums of the skip counts (one all-reduce each when distributed).
    """

    priority = 'LOW'

    def __init__(self, interval: int = 1) -> None:
        self.interval = interval
        self.datasets: List[NuScenesBEVSegDataset] = []
        self.logged_total = 0

    def before_train(self, runner) -> None:
        loop = runner.train_loop
        self.datasets = bev_datasets(loop.dataloader.dataset)
        if hasattr(loop, 'dataloader_iterator') and not isinstance(loop.dataloader_iterator, _NamingIterator):
            loop.dataloader_iterator = _NamingIterator(loop.dataloader_iterator, self.datasets)

    def skipped_total(self) -> int:
        """Skipped samples over all datasets, workers and ranks."""
        total = torch.tensor([sum(dataset.num_skipped for dataset in self.datasets)], dtype=torch.int64)
        if is_distributed():
            all_reduce(total, op='sum')
        return int(total.item())

    def after_train_iter(self, runner, batch_idx: int, data_batch=None, outputs=None) -> None:
        if not self.every_n_train_iters(runner, self.interval) or not any(d.skip_unreadable for d in self.datasets):
            return
        total = self.skipped_total()
        runner.message_hub.update_scalar('train/skipped_unreadable', total)
        if total > self.logged_total:
            print_log(
                f'skip_unreadable: {total} unreadable samples skipped so far (all data workers and ranks)',
                logger='current',
                level=logging.WARNING)
            self.logged_total = total
