"""mmengine's CheckpointHook with checkpoints that are never half written and never lost to a failed save."""
import os.path as osp
from typing import Any, Optional

from mmdet3d.registry import HOOKS
from mmengine.dist import is_main_process
from mmengine.hooks import CheckpointHook

from ..fileio import write_text_atomic
from .atomic_local_backend import ATOMIC_LOCAL_BACKEND

LAST_CHECKPOINT_NAME = 'last_checkpoint'


@HOOKS.register_module()
class AtomicCheckpointHook(CheckpointHook):
    """:class:`mmengine.hooks.CheckpointHook` whose saves survive a kill and a full disk.

    Differences from mmengine's hook (all other arguments and behaviour are the same):

    - Checkpoints go through :class:`AtomicLocalBackend` (temporary file, ``fsync``, rename) when they are
      saved locally and no other backend is configured, so ``iter_N.pth`` is complete or absent.
    - ``last_checkpoint`` is written the same way, after the checkpoint, so it never names a half file.
    - With ``max_keep_ckpts`` the outdated checkpoint is removed *after* the new one is saved (mmengine
      removes it before), so a failed save (a full disk: :class:`~..fileio.DiskFullError`, naming the path
      and the bytes needed) leaves the previous ``max_keep_ckpts`` checkpoints intact.

    Args:
        *args: :class:`mmengine.hooks.CheckpointHook` arguments.
        backend_args: File backend; default ``dict(backend='semibevseg_atomic_local')`` for a local
            ``out_dir``.
        **kwargs: :class:`mmengine.hooks.CheckpointHook` keyword arguments.
    """

    def __init__(self, *args: Any, backend_args: Optional[dict] = None, **kwargs: Any) -> None:
        out_dir = kwargs.get('out_dir', args[4] if len(args) > 4 else None)
        local = out_dir is None or '://' not in str(out_dir)
        if backend_args is None and kwargs.get('file_client_args') is None and local:
            backend_args = dict(backend=ATOMIC_LOCAL_BACKEND)
        super().__init__(*args, backend_args=backend_args, **kwargs)

    def _save_checkpoint_with_step(self, runner, step: int, meta: dict) -> None:
        """Save checkpoint ``step``, then point ``last_checkpoint`` at it, then drop the outdated one."""
        outdated = None
        if self.max_keep_ckpts > 0 and not (self.keep_ckpt_ids and self.keep_ckpt_ids[-1] == step):
            if len(self.keep_ckpt_ids) == self.max_keep_ckpts:
                outdated = self.keep_ckpt_ids.popleft()
            self.keep_ckpt_ids.append(step)
            runner.message_hub.update_info('keep_ckpt_ids', list(self.keep_ckpt_ids))

        ckpt_filename = self.filename_tmpl.format(step)
        self.last_ckpt = self.file_backend.join_path(self.out_dir, ckpt_filename)
        runner.message_hub.update_info('last_ckpt', self.last_ckpt)
        runner.save_checkpoint(
            self.out_dir,
            ckpt_filename,
            self.file_client_args,
            save_optimizer=self.save_optimizer,
            save_param_scheduler=self.save_param_scheduler,
            meta=meta,
            by_epoch=self.by_epoch,
            backend_args=self.backend_args,
            **self.args)
        if not is_main_process():
            return
        write_text_atomic(osp.join(runner.work_dir, LAST_CHECKPOINT_NAME), self.last_ckpt, durable=True)
        if outdated is not None and outdated != step:
            self._remove_checkpoint(self.file_backend.join_path(self.out_dir, self.filename_tmpl.format(outdated)))

    def _remove_checkpoint(self, path: str) -> None:
        if self.file_backend.isfile(path):
            self.file_backend.remove(path)
        elif self.file_backend.isdir(path):  # checkpoints saved by DeepSpeed are folders
            self.file_backend.rmtree(path)
