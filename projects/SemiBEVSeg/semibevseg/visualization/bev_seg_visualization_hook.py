"""Draw BEV prediction panels during validation and testing to the runner's visualizer backends."""
import os.path as osp
from typing import Dict, Optional, Sequence

import mmcv
import numpy as np
import torch
from mmdet3d.registry import HOOKS
from mmengine.fileio import get
from mmengine.hooks import Hook

from ..datasets.bev_palette import BEV_PALETTE
from ..structures import BEV_CLASSES
from .bev_drawing import draw_bev_panel
from .panel_files import ensure_writable_dir, write_image_atomic


@HOOKS.register_module()
class BEVSegVisualizationHook(Hook):
    """Every ``interval`` validation (or test) iterations, a panel of the batch's first sample.

    The panel (:func:`draw_bev_panel`) shows the camera image as the network saw it, the ground truth and
    the prediction in the project palette (invalid cells black), the validity mask and the per-class
    probabilities. It goes to every backend of ``runner.visualizer`` (``LocalVisBackend`` writes
    ``<work_dir>/<timestamp>/vis_data/vis_image/<name>_<step>.png``; ``TensorboardVisBackend`` an image
    summary). Under ``mmdet.TeacherStudentValLoop`` the loop runs twice, once per branch, and the name
    carries the branch: ``val_teacher_batch0_0``, ``val_student_batch0_0`` (batch 0, its sample 0).

    As in mmdet3d, the runtime config lists the hook in ``default_hooks`` with ``draw=False``; nothing is
    drawn until ``draw=True`` (``tools/test.py --show-dir`` / ``--show`` switch it on). With
    ``test_out_dir`` every sample of every test batch is written to ``<test_out_dir>/<name>.png`` (``name``:
    the sample-data token, else the image file's stem), whatever ``interval`` says; the folder must be
    writable before testing starts.

    Args:
        draw: Draw at all.
        interval: Draw when ``batch_idx % interval == 0``.
        draw_val: Draw during validation.
        draw_test: Draw during testing.
        max_samples_per_batch: How many samples of a drawn batch become panels.
        dpi: Panel resolution.
        backend_args: mmengine file backend arguments, for reading images the batch does not carry.
        show: Also display each test panel in a window (needs a display).
        wait_time: Seconds a shown panel stays up (0: until a key press / the window is closed).
        test_out_dir: Folder for one panel file per test sample (``None``: only the visualizer backends).
    """

    priority = 'NORMAL'

    def __init__(self,
                 draw: bool = False,
                 interval: int = 50,
                 draw_val: bool = True,
                 draw_test: bool = True,
                 max_samples_per_batch: int = 1,
                 dpi: int = 80,
                 backend_args: Optional[dict] = None,
                 show: bool = False,
                 wait_time: float = 0.0,
                 test_out_dir: Optional[str] = None) -> None:
        if interval < 1:
            raise ValueError(f'BEVSegVisualizationHook.interval must be >= 1, got {interval}')
        if max_samples_per_batch < 1:
            raise ValueError('BEVSegVisualizationHook.max_samples_per_batch must be >= 1, got '
                             f'{max_samples_per_batch}')
        self.draw = draw
        self.interval = interval
        self.draw_val = draw_val
        self.draw_test = draw_test
        self.max_samples_per_batch = max_samples_per_batch
        self.dpi = dpi
        self.backend_args = backend_args
        self.show = show
        self.wait_time = wait_time
        self.test_out_dir = test_out_dir
        self._written: Dict[str, int] = {}

    def before_test(self, runner) -> None:
        """Check that ``test_out_dir`` can be written before any sample is evaluated."""
        self._written = {}
        if self.draw and self.test_out_dir is not None:
            ensure_writable_dir(self.test_out_dir, 'BEVSegVisualizationHook.test_out_dir')

    def after_val_iter(self,
                       runner,
                       batch_idx: int,
                       data_batch: dict = None,
                       outputs: Optional[Sequence] = None) -> None:
        """Draw the first samples of every ``interval``-th validation batch at step ``runner.iter``."""
        if self.draw and self.draw_val:
            self._draw(runner, 'val', batch_idx, data_batch, outputs, step=runner.iter)

    def after_test_iter(self,
                        runner,
                        batch_idx: int,
                        data_batch: dict = None,
                        outputs: Optional[Sequence] = None) -> None:
        """Draw the first samples of every ``interval``-th test batch (step = batch index); with
        ``test_out_dir`` or ``show``, every sample of every batch."""
        if not (self.draw and self.draw_test):
            return
        if self.test_out_dir is None and not self.show:
            self._draw(runner, 'test', batch_idx, data_batch, outputs, step=batch_idx)
            return
        for index, sample in enumerate(outputs or []):
            panel = self.sample_panel(sample, self._batch_image(data_batch, index))
            name = self._file_name(sample, batch_idx, index)
            if self.test_out_dir is not None:
                write_image_atomic(osp.join(self.test_out_dir, f'{name}.png'), panel)
            if self.show:
                runner.visualizer.show(panel, win_name=name, wait_time=self.wait_time)

    def _file_name(self, sample, batch_idx: int, index: int) -> str:
        """A file-system-safe name unique within this test run."""
        name = sample.metainfo.get('sample_data_token') or osp.splitext(
            osp.basename(sample.metainfo.get('img_path') or ''))[0] or f'batch{batch_idx}_{index}'
        name = ''.join(c if c.isalnum() or c in '-_.' else '_' for c in str(name))
        count = self._written.get(name, 0)
        self._written[name] = count + 1
        return name if count == 0 else f'{name}_{count}'

    # ------------------------------------------------------------------------------------------ drawing
    def _draw(self, runner, mode: str, batch_idx: int, data_batch: Optional[dict], outputs: Optional[Sequence],
              step: int) -> None:
        if not outputs or batch_idx % self.interval != 0:
            return
        branch = self._branch(runner.model)
        prefix = f'{mode}_{branch}' if branch else mode
        for index, sample in enumerate(outputs[:self.max_samples_per_batch]):
            panel = self.sample_panel(sample, self._batch_image(data_batch, index))
            runner.visualizer.add_image(f'{prefix}_batch{batch_idx}_{index}', panel, step=step)

    @staticmethod
    def _branch(model) -> Optional[str]:
        model = getattr(model, 'module', model)  # DDP wrapper
        semi_test_cfg = getattr(model, 'semi_test_cfg', None)
        return semi_test_cfg.get('predict_on') if semi_test_cfg else None

    @staticmethod
    def _batch_image(data_batch: Optional[dict], index: int) -> Optional[np.ndarray]:
        """The batch's ``index``-th input image as ``H x W x 3`` RGB (the resized network input)."""
        try:
            img = data_batch['inputs']['img'][index]
        except (KeyError, IndexError, TypeError):
            return None
        if not isinstance(img, torch.Tensor) or img.dim() != 3 or img.dtype != torch.uint8:
            return None
        return np.ascontiguousarray(img.cpu().numpy().transpose(1, 2, 0)[..., ::-1])  # BGR -> RGB

    def sample_panel(self, sample, image: Optional[np.ndarray] = None) -> np.ndarray:
        """Panel of one predicted ``Det3DDataSample``; reads ``img_path`` when ``image`` is None.

        Raises:
            ValueError: if the sample has no ``pred_bev_seg`` (the hook must follow a BEV segmentor).
        """
        if 'pred_bev_seg' not in sample:
            raise ValueError(f'BEVSegVisualizationHook: sample {sample.metainfo.get("img_path", "?")} has no '
                             'pred_bev_seg; the model must be a BEV segmentor in predict mode')
        if image is None and sample.metainfo.get('img_path'):
            image = mmcv.imfrombytes(get(sample.img_path, backend_args=self.backend_args), channel_order='rgb')
        pred = sample.pred_bev_seg
        gt = sample.gt_bev_seg if 'gt_bev_seg' in sample else None
        name = sample.metainfo.get('sample_data_token') or osp.basename(sample.metainfo.get('img_path', ''))
        return draw_bev_panel(
            image,
            pred.label,
            pred_probs=pred.probs if 'probs' in pred else None,
            gt_labels=None if gt is None else gt.label,
            gt_valid=None if gt is None else gt.valid,
            class_names=BEV_CLASSES,
            palette=BEV_PALETTE,
            title=name or None,
            dpi=self.dpi,
            show_valid=True)
