"""BEVSegVisualizationHook in a real mmengine validation loop: panels every N batches to Local and TensorBoard."""
import glob
import os.path as osp

import cv2
import numpy as np
import pytest
from mmengine.config import Config
from mmengine.registry import init_default_scope
from mmengine.runner import Runner

from projects.SemiBEVSeg.semibevseg.datasets.bev_palette import BEV_PALETTE
from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES
from projects.SemiBEVSeg.semibevseg.visualization import INVALID_COLOUR

PON_CPU_CONFIG = 'configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py'
SEMI_CPU_CONFIG = 'configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py'
NUM_VAL_IMAGES = 6  # 3 batches of 2


def validation_runner(config: str, data_root: str, work_dir: str, interval: int) -> Runner:
    """A Runner that only validates: the config's model (random init) on the first images of the val split."""
    cfg = Config.fromfile(config)
    for key in ('val_dataloader', 'test_dataloader'):
        cfg[key].update(num_workers=0, persistent_workers=False, batch_size=2)
        cfg[key].dataset.update(data_root=data_root.rstrip('/') + '/', indices=NUM_VAL_IMAGES)
    for key in ('train_dataloader', 'train_cfg', 'optim_wrapper', 'param_scheduler'):
        cfg[key] = None
    cfg.default_hooks.checkpoint = None
    cfg.custom_hooks = [hook for hook in cfg.get('custom_hooks', []) if 'MeanTeacher' not in hook['type']]
    cfg.custom_hooks.append(dict(type='BEVSegVisualizationHook', draw=True, interval=interval))
    cfg.work_dir = work_dir
    return Runner.from_cfg(cfg)


def drawn_panels(work_dir: str) -> dict:
    return {osp.basename(path): path for path in glob.glob(osp.join(work_dir, '*', 'vis_data', 'vis_image', '*.png'))}


def tensorboard_image_tags(work_dir: str) -> list:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    tags = []
    for path in glob.glob(osp.join(work_dir, '*', 'vis_data', 'events.out.tfevents.*')):
        accumulator = EventAccumulator(path, size_guidance={'images': 0})
        accumulator.Reload()
        tags += accumulator.Tags()['images']
    return sorted(tags)


def test_panels_of_every_second_batch_reach_local_and_tensorboard_backends(converted_synthetic, tmp_path) -> None:
    init_default_scope('mmdet3d')
    work_dir = str(tmp_path / 'work')
    runner = validation_runner(PON_CPU_CONFIG, converted_synthetic['data_root'], work_dir, interval=2)
    metrics = runner.val()
    assert 'mIoU' in metrics
    panels = drawn_panels(work_dir)
    # Batches 0 and 2 of 3 drawn, at step runner.iter = 0; batch 1 skipped.
    assert sorted(panels) == ['val_batch0_0_0.png', 'val_batch2_0_0.png']
    assert tensorboard_image_tags(work_dir) == ['val_batch0_0', 'val_batch2_0']

    panel = cv2.imread(panels['val_batch0_0_0.png'])[..., ::-1]
    colours = {tuple(int(v) for v in c) for c in panel.reshape(-1, 3)}
    ground_truth = runner.val_dataloader.dataset[0]['data_samples'].gt_bev_seg
    drivable = ground_truth.label[BEV_CLASSES.index('drivable_area')] & ground_truth.valid[0]
    assert drivable.sum() > 100, 'the first val sample should see road; the colour check below relies on it'
    assert BEV_PALETTE[BEV_CLASSES.index('drivable_area')] in colours  # ground truth in the project palette
    assert INVALID_COLOUR in colours  # invalid cells (outside the view, occluded) drawn black
    # The camera image as the network saw it: the first sample's resized input appears in the panel.
    assert panel.shape[0] > 300 and panel.shape[1] > 400


def test_teacher_and_student_panels_under_the_teacher_student_loop(converted_synthetic, tmp_path) -> None:
    init_default_scope('mmdet3d')
    work_dir = str(tmp_path / 'work')
    runner = validation_runner(SEMI_CPU_CONFIG, converted_synthetic['data_root'], work_dir, interval=3)
    runner.val()  # mmdet's TeacherStudentValLoop logs its metrics and returns None
    assert runner.message_hub.get_scalar('val/teacher/mIoU') is not None
    assert sorted(drawn_panels(work_dir)) == ['val_student_batch0_0_0.png', 'val_teacher_batch0_0_0.png']


def test_hook_refuses_a_bad_interval_and_outputs_without_bev_predictions() -> None:
    from mmdet3d.structures import Det3DDataSample

    from projects.SemiBEVSeg.semibevseg.visualization import BEVSegVisualizationHook
    with pytest.raises(ValueError, match='interval must be >= 1'):
        BEVSegVisualizationHook(interval=0)
    with pytest.raises(ValueError, match='has no pred_bev_seg'):
        BEVSegVisualizationHook().sample_panel(
            Det3DDataSample(metainfo=dict(img_path='x.jpg')), image=np.zeros((4, 4, 3), np.uint8))
