"""A tiny mmengine Runner (a linear model on random vectors) for checkpoint and preemption tests.

``toy_config.py`` is the same run as a config for ``tools/train.py`` (with ``tests/test_engine`` on
``PYTHONPATH``). Also a script: ``python toy_runner.py WORK_DIR MODE [MAX_ITERS]`` trains in a fresh process,
where MODE is ``plain``, ``kill-mid-write`` (SIGKILL itself half way through writing checkpoint 2) or
``sigterm-twice`` (SIGTERM itself at iteration 2 and again half way through the preemption save).
"""
import os
import signal
import sys
import uuid
from typing import Any, Callable, List, Optional

import torch
from torch import nn

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
if REPO_ROOT not in sys.path:
    sys.path.insert(0, REPO_ROOT)

from mmdet3d.registry import DATASETS, MODELS  # noqa: E402
from mmengine.model import BaseModel  # noqa: E402
from mmengine.runner import Runner  # noqa: E402

import projects.SemiBEVSeg.semibevseg  # noqa: E402,F401  (registers the hooks)

TOY_CONFIG = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'toy_config.py')


@MODELS.register_module(force=True)
class ToyModel(BaseModel):
    """``y = w x + b`` on 4-vectors, with a squared-error loss."""

    def __init__(self) -> None:
        super().__init__()
        self.linear = nn.Linear(4, 1)
        generator = torch.Generator().manual_seed(1)
        with torch.no_grad():  # the same initial weights in every process
            self.linear.weight.copy_(torch.randn(1, 4, generator=generator))
            self.linear.bias.zero_()

    def forward(self, inputs: torch.Tensor, labels: Optional[torch.Tensor] = None, mode: str = 'tensor') -> Any:
        outputs = self.linear(inputs)
        if mode == 'loss':
            return dict(loss=((outputs - labels)**2).mean())
        return outputs


@DATASETS.register_module(force=True)
class ToyDataset(torch.utils.data.Dataset):
    """Sixteen fixed random samples."""

    def __init__(self) -> None:
        generator = torch.Generator().manual_seed(0)
        self.inputs = torch.randn(16, 4, generator=generator)
        self.labels = torch.randn(16, 1, generator=generator)

    def __len__(self) -> int:
        return len(self.inputs)

    def __getitem__(self, index: int) -> dict:
        return dict(inputs=self.inputs[index], labels=self.labels[index])


def build_toy_runner(work_dir: str,
                     max_iters: int = 4,
                     checkpoint: Optional[dict] = None,
                     custom_hooks: Optional[List[dict]] = None,
                     resume: bool = False,
                     load_from: Optional[str] = None) -> Runner:
    """A Runner with the project's AtomicCheckpointHook (every iteration by default) and PreemptionHook."""
    checkpoint = dict(dict(type='AtomicCheckpointHook', interval=1, by_epoch=False), **(checkpoint or {}))
    return Runner(
        model=ToyModel(),
        work_dir=work_dir,
        experiment_name=f'toy-{uuid.uuid4().hex[:8]}',
        train_dataloader=dict(
            dataset=ToyDataset(),
            sampler=dict(type='DefaultSampler', shuffle=True),
            batch_size=2,
            num_workers=0,
            collate_fn=dict(type='default_collate')),
        optim_wrapper=dict(optimizer=dict(type='SGD', lr=0.1, momentum=0.9)),
        train_cfg=dict(by_epoch=False, max_iters=max_iters),
        default_hooks=dict(
            checkpoint=checkpoint, logger=dict(type='LoggerHook', interval=1), preemption=dict(type='PreemptionHook')),
        custom_hooks=custom_hooks or [],
        default_scope='mmdet3d',
        randomness=dict(seed=0),
        resume=resume,
        load_from=load_from,
        log_level='WARNING',
        visualizer=dict(type='Visualizer', vis_backends=[]))


def _patch_writes_of(name: str, action: Callable[[], None]) -> None:
    """Call ``action`` after half the bytes of the first write of a temporary file of ``name``."""
    real_write = os.write

    def write(fd: int, data: Any) -> int:
        try:
            target = os.readlink(f'/proc/self/fd/{fd}')
        except OSError:
            target = ''
        if os.path.basename(target).startswith(name + '.') and len(data) > 1:
            os.write = real_write
            written = real_write(fd, bytes(data[:len(data) // 2]))
            action()
            return written
        return real_write(fd, data)

    os.write = write


def main() -> None:
    work_dir, mode = sys.argv[1], sys.argv[2]
    max_iters = int(sys.argv[3]) if len(sys.argv) > 3 else 4
    custom_hooks = []
    if mode == 'kill-mid-write':
        _patch_writes_of('iter_2.pth', lambda: os.kill(os.getpid(), signal.SIGKILL))
    elif mode == 'sigterm-twice':
        custom_hooks = [dict(type='SignalAtIterationHook', iteration=2)]
        _patch_writes_of('iter_2.pth', lambda: os.kill(os.getpid(), signal.SIGTERM))
    checkpoint = dict(interval=1000) if mode == 'sigterm-twice' else None
    runner = build_toy_runner(
        work_dir, max_iters, checkpoint=checkpoint, custom_hooks=custom_hooks, resume=mode == 'resume')
    from projects.SemiBEVSeg.semibevseg.engine import PREEMPTED_EXIT_STATUS, TrainingPreempted
    try:
        runner.train()
    except TrainingPreempted as preempted:
        print(preempted, file=sys.stderr)
        sys.exit(PREEMPTED_EXIT_STATUS)


if __name__ == '__main__':
    from mmdet3d.registry import HOOKS
    from mmengine.hooks import Hook

    @HOOKS.register_module()
    class SignalAtIterationHook(Hook):
        """Send SIGTERM to this process during iteration ``iteration`` (1-based)."""

        priority = 'VERY_HIGH'

        def __init__(self, iteration: int) -> None:
            self.iteration = iteration

        def after_train_iter(self, runner, batch_idx: int, data_batch=None, outputs=None) -> None:
            if runner.iter + 1 == self.iteration:
                os.kill(os.getpid(), signal.SIGTERM)

    main()
