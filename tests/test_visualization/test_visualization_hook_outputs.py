"""BEVSegVisualizationHook outside the loop: off by default, every test sample to test_out_dir, named uniquely."""
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
import torch
from mmdet3d.structures import Det3DDataSample
from mmengine.structures import PixelData

from projects.SemiBEVSeg.semibevseg.visualization import BEVSegVisualizationHook, write_image_atomic


class _Visualizer:

    def __init__(self) -> None:
        self.added, self.shown = [], []

    def add_image(self, name: str, image: np.ndarray, step: int = 0) -> None:
        self.added.append(name)

    def show(self, image: np.ndarray, win_name: str = '', wait_time: float = 0) -> None:
        self.shown.append((win_name, wait_time))


def _runner() -> SimpleNamespace:
    return SimpleNamespace(visualizer=_Visualizer(), model=torch.nn.Module(), iter=0)


def _sample(token: str) -> Det3DDataSample:
    sample = Det3DDataSample(metainfo=dict(sample_data_token=token, img_path=f'/nowhere/{token}.jpg'))
    label = torch.zeros(14, 196, 200, dtype=torch.bool)
    label[0, :50] = True
    sample.pred_bev_seg = PixelData(label=label, probs=label.float())
    sample.gt_bev_seg = PixelData(label=label, valid=torch.ones(1, 196, 200, dtype=torch.bool))
    return sample


def _batch(size: int) -> dict:
    return dict(inputs=dict(img=[torch.zeros(3, 30, 40, dtype=torch.uint8) for _ in range(size)]))


def test_default_hook_draws_nothing() -> None:
    hook, runner = BEVSegVisualizationHook(interval=1), _runner()
    hook.after_val_iter(runner, 0, _batch(1), [_sample('a')])
    hook.after_test_iter(runner, 0, _batch(1), [_sample('a')])
    assert runner.visualizer.added == [] and runner.visualizer.shown == []


def test_test_out_dir_gets_every_sample_of_every_batch(tmp_path: Path) -> None:
    out_dir = tmp_path / 'panels'
    hook, runner = BEVSegVisualizationHook(draw=True, interval=50, test_out_dir=str(out_dir)), _runner()
    hook.before_test(runner)
    hook.after_test_iter(runner, 0, _batch(2), [_sample('tok_a'), _sample('tok/b')])
    hook.after_test_iter(runner, 1, _batch(1), [_sample('tok_a')])  # a repeated name is not overwritten
    assert sorted(p.name for p in out_dir.iterdir()) == ['tok_a.png', 'tok_a_1.png', 'tok_b.png']
    panel = cv2.imread(str(out_dir / 'tok_a.png'))
    assert panel is not None and panel.shape[0] > 200
    assert runner.visualizer.added == []  # the files replace the backend images in this mode


def test_show_displays_every_sample_with_the_wait_time() -> None:
    hook, runner = BEVSegVisualizationHook(draw=True, show=True, wait_time=0.5), _runner()
    hook.after_test_iter(runner, 3, _batch(2), [_sample('a'), _sample('b')])
    assert runner.visualizer.shown == [('a', 0.5), ('b', 0.5)]


def test_unwritable_test_out_dir_fails_before_testing(tmp_path: Path) -> None:
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    hook = BEVSegVisualizationHook(draw=True, test_out_dir=str(blocker / 'panels'))
    with pytest.raises(OSError, match=r"test_out_dir '.*file/panels' cannot be written"):
        hook.before_test(_runner())


def test_atomic_image_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    image = np.zeros((8, 9, 3), np.uint8)
    image[..., 0] = 255  # red in RGB
    write_image_atomic(str(tmp_path / 'x.png'), image)
    assert [p.name for p in tmp_path.iterdir()] == ['x.png']
    assert tuple(cv2.imread(str(tmp_path / 'x.png'))[0, 0]) == (0, 0, 255)  # BGR on disk


def test_panel_shows_the_validity_mask_as_its_own_map() -> None:
    from projects.SemiBEVSeg.semibevseg.visualization import draw_bev_panel
    labels = np.zeros((14, 196, 200), bool)
    invalid = np.zeros((196, 200), bool)  # every cell invalid: each BEV map of the panel is black

    def black_pixels(show_valid: bool) -> int:
        panel = draw_bev_panel(None, labels, gt_labels=labels, gt_valid=invalid, show_valid=show_valid)
        return int((panel.reshape(-1, 3) == 0).all(axis=1).sum())

    assert black_pixels(True) > 1.3 * black_pixels(False)  # ground truth, prediction and validity vs two maps
