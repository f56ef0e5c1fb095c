"""Checkpoints written by the real Runner resume and load under torch's weights_only default, and a
checkpoint carrying an arbitrary pickled object is refused."""
import os
import pickle
import subprocess
import sys

import pytest
import torch
from mmengine.dataset import DefaultSampler
from mmengine.model import BaseModel
from mmengine.runner import Runner, load_checkpoint
from torch.utils.data import Dataset

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the safe globals)
from projects.SemiBEVSeg.semibevseg.engine import history_buffer_getattr


class ToyRegressionDataset(Dataset):
    """Eight fixed samples of a noiseless linear map."""

    def __init__(self) -> None:
        generator = torch.Generator().manual_seed(0)
        self.inputs = torch.randn(8, 4, generator=generator)
        self.targets = self.inputs @ torch.arange(4.0)

    def __len__(self) -> int:
        return len(self.inputs)

    def __getitem__(self, index: int) -> dict:
        return dict(inputs=self.inputs[index], target=self.targets[index])


class ToyRegressor(BaseModel):
    """A linear model with a BatchNorm buffer, so both parameters and buffers are checkpointed."""

    def __init__(self) -> None:
        super().__init__()
        self.norm = torch.nn.BatchNorm1d(4)
        self.linear = torch.nn.Linear(4, 1)

    def forward(self, inputs: torch.Tensor, target: torch.Tensor, mode: str = 'tensor'):
        prediction = self.linear(self.norm(inputs)).squeeze(-1)
        if mode == 'loss':
            return dict(loss=((prediction - target)**2).mean())
        return prediction


def build_runner(work_dir: str, max_iters: int, resume: bool = False, load_from: str = None) -> Runner:
    torch.manual_seed(0)  # the model is built before the Runner seeds
    return Runner(
        model=ToyRegressor(),
        work_dir=work_dir,
        train_dataloader=dict(
            dataset=ToyRegressionDataset(),
            sampler=dict(type=DefaultSampler, shuffle=True),
            batch_size=2,
            num_workers=0,
            collate_fn=dict(type='default_collate')),
        optim_wrapper=dict(optimizer=dict(type='Adam', lr=1e-2)),
        train_cfg=dict(by_epoch=False, max_iters=max_iters),
        default_hooks=dict(
            checkpoint=dict(type='CheckpointHook', interval=3, by_epoch=False),
            logger=dict(type='LoggerHook', interval=1)),
        randomness=dict(seed=0),
        resume=resume,
        load_from=load_from,
        default_scope='mmengine',
        experiment_name=f'toy_{max_iters}_{resume}_{os.path.basename(work_dir)}')


def test_resume_continues_from_checkpoint(tmp_path) -> None:
    work_dir = str(tmp_path / 'run')
    build_runner(work_dir, max_iters=3).train()
    checkpoint_path = os.path.join(work_dir, 'iter_3.pth')
    assert os.path.isfile(checkpoint_path)
    # The checkpoint really contains the objects that need the allow-list.
    assert 'message_hub' in torch.load(checkpoint_path, map_location='cpu')

    resumed = build_runner(work_dir, max_iters=6, resume=True)
    resumed.train()
    assert resumed.iter == 6
    assert os.path.isfile(os.path.join(work_dir, 'iter_6.pth'))

    uninterrupted = build_runner(str(tmp_path / 'straight'), max_iters=6)
    uninterrupted.train()
    for name, value in uninterrupted.model.state_dict().items():
        torch.testing.assert_close(resumed.model.state_dict()[name], value, msg=name)


def test_fresh_process_loads_a_runner_checkpoint(tmp_path) -> None:
    # A new process has built no HistoryBuffer yet, as when `tools/train.py --resume` starts.
    work_dir = str(tmp_path / 'run')
    build_runner(work_dir, max_iters=3).train()
    code = ('import torch, projects.SemiBEVSeg.semibevseg; '
            f'print(torch.load({os.path.join(work_dir, "iter_3.pth")!r}, map_location="cpu")["meta"]["iter"])')
    result = subprocess.run([sys.executable, '-c', code],
                            capture_output=True,
                            text=True,
                            cwd=os.path.join(os.path.dirname(__file__), '..', '..'))
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip().endswith('3')


def test_load_from_warm_starts_weights(tmp_path) -> None:
    work_dir = str(tmp_path / 'run')
    trained = build_runner(work_dir, max_iters=3)
    trained.train()
    model = ToyRegressor()
    load_checkpoint(model, os.path.join(work_dir, 'iter_3.pth'), map_location='cpu')
    torch.testing.assert_close(model.linear.weight, trained.model.linear.weight)


class _Payload:

    def __reduce__(self):
        return (os.system, ('echo pwned > /dev/null', ))


def test_checkpoint_with_arbitrary_object_is_refused(tmp_path) -> None:
    path = tmp_path / 'tampered.pth'
    torch.save(dict(state_dict=dict(weight=torch.zeros(1)), meta=_Payload()), path)
    with pytest.raises(pickle.UnpicklingError):
        load_checkpoint(ToyRegressor(), str(path), map_location='cpu')


def test_restricted_getattr_only_resolves_statistics_methods() -> None:
    from mmengine.logging import HistoryBuffer
    assert history_buffer_getattr(HistoryBuffer, 'mean') is HistoryBuffer.mean
    with pytest.raises(pickle.UnpicklingError):
        history_buffer_getattr(HistoryBuffer, '__init__')
    with pytest.raises(pickle.UnpicklingError):
        history_buffer_getattr(os, 'system')
