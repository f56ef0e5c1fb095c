"""A data-loader worker killed during training ends the run with a message naming the worker and the last
sample it loaded (not a hang, not just a pid); the skip_unreadable count is summed over the workers."""
import os
import os.path as osp
import signal
from types import SimpleNamespace

import pytest
import torch
from bev_sample_files import write_info, write_samples
from mmengine.registry import init_default_scope

from projects.SemiBEVSeg.semibevseg.datasets import NuScenesBEVSegDataset
from projects.SemiBEVSeg.semibevseg.engine import DataLoaderFaultHook


class KillWorkerAt:
    """Pipeline step: SIGKILL the data-loader worker that loads ``image`` (as the OOM killer would)."""

    def __init__(self, image: str) -> None:
        self.image = image

    def __call__(self, results: dict) -> dict:
        if results['img_path'].endswith(self.image) and torch.utils.data.get_worker_info() is not None:
            os.kill(os.getpid(), signal.SIGKILL)
        return dict(img_path=results['img_path'])


class Unreadable:
    """Pipeline step: raise OSError for the images in ``images`` (a truncated file, say)."""

    def __init__(self, images: tuple) -> None:
        self.images = images

    def __call__(self, results: dict) -> dict:
        if results['img_path'].endswith(self.images):
            raise OSError(f'cannot read {results["img_path"]}')
        return dict(img_path=results['img_path'])


def bev_dataset(root: str, pipeline: list, **kwargs) -> NuScenesBEVSegDataset:
    init_default_scope('mmdet3d')
    write_samples(root, num_samples=8)
    write_info(osp.join(root, 'infos.json'), write_samples(root, num_samples=8))
    return NuScenesBEVSegDataset(ann_file='infos.json', data_root=root, with_label=False, pipeline=pipeline, **kwargs)


def loader(dataset, workers: int = 2) -> torch.utils.data.DataLoader:
    return torch.utils.data.DataLoader(
        dataset,
        batch_size=1,
        num_workers=workers,
        collate_fn=lambda batch: batch,
        multiprocessing_context='fork',
        timeout=120)


def test_killed_worker_is_named_with_its_last_sample(tmp_path) -> None:
    dataset = bev_dataset(str(tmp_path), [KillWorkerAt('samples/5.jpg')])
    train_loop = SimpleNamespace(dataloader=loader(dataset))
    train_loop.dataloader_iterator = iter(train_loop.dataloader)
    hook = DataLoaderFaultHook()
    hook.before_train(SimpleNamespace(train_loop=train_loop))
    with pytest.raises(RuntimeError) as error:
        for _ in train_loop.dataloader_iterator:
            pass
    message = str(error.value)
    assert message.startswith('a data-loader worker died during training: worker 1 (pid ')
    assert f'data_list[5] of {dataset.ann_file}' in message and osp.join(str(tmp_path), 'samples/5.jpg') in message
    assert 'sample_data_token' in message


def test_skip_count_is_summed_over_workers(tmp_path, mmengine_messages) -> None:
    unreadable = ('samples/2.jpg', 'samples/3.jpg', 'samples/6.jpg')
    dataset = bev_dataset(str(tmp_path), [Unreadable(unreadable)], skip_unreadable=True)
    batches = list(loader(dataset))
    assert len(batches) == 8  # each skipped sample replaced by another
    assert dataset.num_skipped >= 3  # a replacement may itself be unreadable
    hook = DataLoaderFaultHook()
    hook.datasets = [dataset]
    assert hook.skipped_total() == dataset.num_skipped
    runner = SimpleNamespace(iter=0, message_hub=SimpleNamespace(update_scalar=lambda *args: None))
    hook.after_train_iter(runner, 0)
    expected = f'{dataset.num_skipped} unreadable samples skipped so far (all data workers and ranks)'
    assert any(expected in message for message in mmengine_messages)
