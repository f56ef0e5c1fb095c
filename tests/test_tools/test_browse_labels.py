"""tools/misc/browse_labels.py draws image | palette-coloured labels (invalid black) | validity mask."""
import os
import os.path as osp
import sys

import cv2
import pytest

from projects.SemiBEVSeg.semibevseg.datasets import BEV_PALETTE

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
sys.path.insert(0, osp.join(REPO_ROOT, 'tools', 'misc'))
import browse_labels  # noqa: E402


def test_panels_show_labels_in_the_palette_and_invalid_cells_black(converted_synthetic: dict, tmp_path) -> None:
    browse_labels.main([converted_synthetic['val_info'], '--out-dir', str(tmp_path), '--num', '3'])
    panels = sorted(os.listdir(tmp_path))
    assert len(panels) == 3 and all(name.endswith('.png') for name in panels)
    panel = cv2.cvtColor(cv2.imread(str(tmp_path / panels[0])), cv2.COLOR_BGR2RGB)
    colours = {tuple(colour) for colour in panel.reshape(-1, 3)}
    assert BEV_PALETTE[0] in colours  # drivable area
    assert (0, 0, 0) in colours  # invalid cells
    assert panel.shape[0] > browse_labels.PANEL_HEIGHT


def test_unlabeled_split_is_refused(converted_synthetic: dict, tmp_path) -> None:
    with pytest.raises(SystemExit, match='has no labeled samples'):
        browse_labels.main([converted_synthetic['unlabeled_info'], '--out-dir', str(tmp_path)])
