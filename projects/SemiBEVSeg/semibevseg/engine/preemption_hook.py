"""SIGTERM (what slurm and Kubernetes send before killing a job): checkpoint at the next iteration, then exit.

A process-wide signal dispatcher is installed when the hook is built, before the data-loader workers are
forked, so that the workers inherit it and ignore the signal (the trainer ends them; a worker killed by
the SIGTERM slurm sends to every process of the step would otherwise crash the trainer before it saves).
While training runs, the dispatcher only records the request; :class:`PreemptionHook` acts on it after
the iteration's other hooks (optimizer step, EMA update, scheduler, regular checkpoint) have run, saves a
checkpoint through the run's checkpoint hook and raises :class:`TrainingPreempted`, which
``tools/train.py`` turns into exit status :data:`PREEMPTED_EXIT_STATUS`. Further signals while it saves are
counted and ignored, so a second SIGTERM cannot interrupt the save. Outside training (building the model,
testing) a signal has its usual effect.
"""
import logging
import os
import os.path as osp
import signal
from typing import Dict, Optional, Sequence

import torch
from mmdet3d.registry import HOOKS
from mmengine.dist import all_reduce, is_distributed, is_main_process
from mmengine.hooks import CheckpointHook, Hook
from mmengine.logging import print_log

from ..fileio import write_text_atomic
from .atomic_checkpoint_hook import LAST_CHECKPOINT_NAME
from .atomic_local_backend import ATOMIC_LOCAL_BACKEND

# sysexits.h EX_TEMPFAIL, "temporary failure, the user is invited to retry": distinct from a crash (1), from
# a death by SIGTERM (143) and SIGKILL (137). tools/slurm_train.sh requeues on it.
PREEMPTED_EXIT_STATUS = 75

_ACTIVE_HOOK: Optional['PreemptionHook'] = None
_OWNER_PID: Optional[int] = None
_ORIGINAL_HANDLERS: Dict[int, object] = {}


class TrainingPreempted(Exception):
    """Training stopped on a signal after saving a checkpoint; resume with ``--resume``.

    Attributes:
        signal_name: The signal, e.g. ``'SIGTERM'``.
        iteration: Iterations completed (the checkpoint's ``meta.iter``).
        checkpoint: Path of the checkpoint saved.
    """

    def __init__(self, signal_name: str, iteration: int, checkpoint: str) -> None:
        super().__init__(f'training preempted by {signal_name} after iteration {iteration}; checkpoint saved to '
                         f'{checkpoint}; continue with --resume')
        self.signal_name, self.iteration, self.checkpoint = signal_name, iteration, checkpoint


def _dispatch(signum: int, frame: object) -> None:
    """The installed handler: record the request, ignore it in a worker, or act as before outside training."""
    if os.getpid() != _OWNER_PID:
        return  # a data-loader worker forked from the trainer: the trainer shuts it down
    hook = _ACTIVE_HOOK
    if hook is not None:
        hook.request(signum)
        return
    original = _ORIGINAL_HANDLERS.get(signum, signal.SIG_DFL)
    if callable(original):
        original(signum, frame)
    elif original != signal.SIG_IGN:  # SIG_DFL: terminate as if no handler had been installed
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


def _install_dispatcher(signal_names: Sequence[str]) -> None:
    global _OWNER_PID
    _OWNER_PID = os.getpid()
    for name in signal_names:
        signum = getattr(signal, name)
        current = signal.getsignal(signum)
        if current is not _dispatch:
            _ORIGINAL_HANDLERS[signum] = current
            signal.signal(signum, _dispatch)


@HOOKS.register_module()
class PreemptionHook(Hook):
    """Save a checkpoint at the iteration boundary after SIGTERM and stop with :class:`TrainingPreempted`.

    All ranks stop at the same iteration (the request is all-reduced every iteration). A signal at the
    last iteration lets training finish normally. Iteration-based loops save through the run's
    :class:`mmengine.hooks.CheckpointHook` (``last_checkpoint``, ``max_keep_ckpts`` as usual); without one
    the hook writes ``iter_<n>.pth`` and ``last_checkpoint`` itself, atomically.

    Args:
        signals: Signal names to act on; add ``'SIGUSR1'`` for ``sbatch --signal=USR1@<seconds>``.
    """

    priority = 'LOWEST'  # after the optimizer step, EMA teacher, scheduler and the regular checkpoint

    def __init__(self, signals: Sequence[str] = ('SIGTERM', )) -> None:
        for name in signals:
            if not isinstance(getattr(signal, str(name), None), signal.Signals):
                raise ValueError(f'PreemptionHook.signals: unknown signal {name!r}')
        self.signals = tuple(signals)
        self.requested: Optional[int] = None
        self.ignored_repeats = 0
        _install_dispatcher(self.signals)

    def request(self, signum: int) -> None:
        """Record a signal (called from the signal handler: no I/O beyond one ``os.write``)."""
        if self.requested is None:
            self.requested = signum
            message = f'{signal.Signals(signum).name} received: saving a checkpoint after this iteration\n'
        else:
            self.ignored_repeats += 1
            message = f'{signal.Signals(signum).name} received again: ignored, the checkpoint is being saved\n'
        try:
            os.write(2, message.encode())
        except OSError:
            pass

    def before_train(self, runner) -> None:
        global _ACTIVE_HOOK
        _install_dispatcher(self.signals)  # again, in case other code replaced the handlers since
        self.requested, self.ignored_repeats = None, 0
        _ACTIVE_HOOK = self

    def after_train(self, runner) -> None:
        global _ACTIVE_HOOK
        if _ACTIVE_HOOK is self:
            _ACTIVE_HOOK = None

    def _agreed_request(self) -> int:
        flag = torch.tensor([self.requested or 0], dtype=torch.int64)
        if is_distributed():
            all_reduce(flag, op='max')
        return int(flag.item())

    def after_train_iter(self, runner, batch_idx: int, data_batch=None, outputs=None) -> None:
        signum = self._agreed_request()
        if not signum:
            return
        if self.requested is None:
            self.requested = signum  # another rank got it first
        step = runner.iter + 1
        checkpoint = self._save(runner, step)
        name = signal.Signals(signum).name
        if self.is_last_train_iter(runner):
            print_log(
                f'{name} received at the last iteration: training ends normally',
                logger='current',
                level=logging.WARNING)
            return
        print_log(
            f'{name}: checkpoint of iteration {step} saved to {checkpoint}; stopping (exit status '
            f'{PREEMPTED_EXIT_STATUS}), continue with --resume',
            logger='current',
            level=logging.WARNING)
        raise TrainingPreempted(name, step, checkpoint)

    def _save(self, runner, step: int) -> str:
        """Save checkpoint ``step`` unless the checkpoint hook already saved it this iteration; its path."""
        checkpoint_hook = next((hook for hook in runner.hooks if isinstance(hook, CheckpointHook)), None)
        if checkpoint_hook is not None and not checkpoint_hook.by_epoch:
            path = checkpoint_hook.file_backend.join_path(checkpoint_hook.out_dir,
                                                          checkpoint_hook.filename_tmpl.format(step))
            if runner.message_hub.get_info('last_ckpt') != path:
                checkpoint_hook._save_checkpoint(runner)
            return path
        filename = f'iter_{step}.pth'
        runner.save_checkpoint(
            runner.work_dir,
            filename,
            meta=dict(epoch=runner.epoch, iter=step),
            by_epoch=False,
            backend_args=dict(backend=ATOMIC_LOCAL_BACKEND))
        path = osp.join(runner.work_dir, filename)
        if is_main_process():
            write_text_atomic(osp.join(runner.work_dir, LAST_CHECKPOINT_NAME), path, durable=True)
        return path
