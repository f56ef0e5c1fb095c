"""tools/test.py: --out dumps predictions (as mmdet), --out-metrics the metrics JSON, --show-dir one panel per image."""
import importlib.util
import json
import os
from pathlib import Path

import numpy as np
import pytest
import torch

REPO_ROOT = Path(__file__).resolve().parents[2]
CPU_CONFIG = str(REPO_ROOT / 'configs' / 'pon' / 'pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py')
NUM_TEST_IMAGES = 3  # batches of 2 and 1


def _load_tool():
    spec = importlib.util.spec_from_file_location('semibevseg_test_tool', REPO_ROOT / 'tools' / 'test.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


test_tool = _load_tool()


@pytest.fixture(scope='module')
def random_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> str:
    """A checkpoint of the CPU config's model at its random initialisation (what matters here is the plumbing)."""
    from mmdet3d.registry import MODELS
    from mmengine.registry import init_default_scope

    from projects.SemiBEVSeg.semibevseg.engine import load_config
    cfg = load_config(CPU_CONFIG)
    init_default_scope(cfg.default_scope)
    torch.manual_seed(0)
    model = MODELS.build(cfg.model)
    path = tmp_path_factory.mktemp('checkpoint') / 'random.pth'
    torch.save(dict(state_dict=model.state_dict(), meta=dict()), path)
    return str(path)


def _options(converted: dict) -> list:
    root = converted['data_root'].rstrip('/') + '/'
    return [
        f'test_dataloader.dataset.data_root={root}', f'test_dataloader.dataset.indices={NUM_TEST_IMAGES}',
        'test_dataloader.num_workers=0', 'test_dataloader.persistent_workers=False', 'test_dataloader.batch_size=2'
    ]


def _exit_message(argv: list) -> str:
    with pytest.raises(SystemExit) as info:
        test_tool.main(argv)
    return str(info.value.code)


def test_out_dumps_predictions_show_dir_writes_a_panel_per_image_and_metrics_agree(converted_synthetic: dict,
                                                                                   random_checkpoint: str,
                                                                                   tmp_path: Path) -> None:
    from projects.SemiBEVSeg.semibevseg.evaluation import load_bev_predictions
    predictions_file, metrics_file = tmp_path / 'out' / 'predictions.pkl', tmp_path / 'metrics.json'
    show_dir = tmp_path / 'panels'
    test_tool.main([
        CPU_CONFIG, random_checkpoint, '--work-dir',
        str(tmp_path / 'work'), '--out',
        str(predictions_file), '--out-metrics',
        str(metrics_file), '--show-dir',
        str(show_dir), '--cfg-options', *_options(converted_synthetic)
    ])

    data_list = json.loads(Path(converted_synthetic['val_info']).read_text())['data_list'][:NUM_TEST_IMAGES]
    # One panel per test image (not only every interval-th batch), named after its sample-data token.
    assert sorted(p.name for p in show_dir.iterdir()) == sorted(f'{d["sample_data_token"]}.png' for d in data_list)
    import cv2
    panel = cv2.imread(str(show_dir / f'{data_list[0]["sample_data_token"]}.png'))
    assert panel is not None and panel.shape[0] > 300 and panel.shape[1] > 400

    predictions = load_bev_predictions(str(predictions_file))
    assert [p['sample_data_token'] for p in predictions] == [d['sample_data_token'] for d in data_list]
    assert all(p['pred_label'].shape == (14, 196, 200) and p['pred_label'].dtype == bool for p in predictions)
    assert sorted(os.listdir(predictions_file.parent)) == ['predictions.pkl']  # no temporary file left

    # The dumped predictions are the ones the metric scored: recompute drivable-area IoU from them.
    from projects.SemiBEVSeg.semibevseg.datasets.transforms import read_bev_label
    from projects.SemiBEVSeg.semibevseg.structures import decode_bev_label
    tp = fp = fn = 0
    for prediction, item in zip(predictions, data_list):
        labels, valid = decode_bev_label(
            read_bev_label(os.path.join(converted_synthetic['data_root'], item['label_path'])))
        pred, gt = prediction['pred_label'][0] & valid, labels[0].astype(bool) & valid
        tp, fp, fn = tp + (pred & gt).sum(), fp + (pred & ~gt).sum(), fn + (~pred & gt).sum()
    metrics = json.loads(metrics_file.read_text())
    assert tp + fn > 0, 'the first test images should see road (else the IoU below is 0 / 0)'
    assert metrics['IoU_drivable_area'] == pytest.approx(tp / (tp + fp + fn), abs=1e-6)


def test_unwritable_show_dir_is_named_and_nothing_runs(random_checkpoint: str, tmp_path: Path) -> None:
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder')
    message = _exit_message(
        [CPU_CONFIG, random_checkpoint, '--work-dir',
         str(tmp_path / 'work'), '--show-dir',
         str(blocker / 'panels')])
    assert '--show-dir' in message and str(blocker / 'panels') in message and 'cannot be written' in message
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a_file']  # no work dir, no partial output


def test_out_with_a_json_name_points_to_out_metrics(random_checkpoint: str, tmp_path: Path) -> None:
    message = _exit_message([CPU_CONFIG, random_checkpoint, '--out', str(tmp_path / 'metrics.json')])
    assert 'must end with .pkl' in message and '--out-metrics' in message
    assert list(tmp_path.iterdir()) == []


def test_show_without_a_display_is_refused(random_checkpoint: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv('DISPLAY', raising=False)
    monkeypatch.delenv('WAYLAND_DISPLAY', raising=False)
    monkeypatch.setattr(test_tool.sys, 'platform', 'linux')
    assert '--show needs a display' in _exit_message([CPU_CONFIG, random_checkpoint, '--show'])


def test_show_dir_switches_on_the_default_visualization_hook() -> None:
    from projects.SemiBEVSeg.semibevseg.engine import load_config
    cfg = load_config(CPU_CONFIG)
    assert cfg.default_hooks.visualization == dict(type='BEVSegVisualizationHook', draw=False)
    args = test_tool.parse_args([CPU_CONFIG, 'x.pth', '--show-dir', 'rel/panels'])
    test_tool.trigger_visualization_hook(cfg, args)
    hook = cfg.default_hooks.visualization
    assert hook.draw and not hook.show and hook.test_out_dir == os.path.abspath('rel/panels')
    test_tool.add_prediction_dump(cfg, test_tool.parse_args([CPU_CONFIG, 'x.pth', '--out', 'p.pkl']))
    assert [m['type'] for m in cfg.test_evaluator] == ['BEVSegMetric', 'DumpBEVSegPredictions']
    assert cfg.val_evaluator['type'] == 'BEVSegMetric'  # the validation evaluator is left alone


def test_dump_metric_refuses_a_non_pickle_name() -> None:
    from projects.SemiBEVSeg.semibevseg.evaluation import DumpBEVSegPredictions
    with pytest.raises(ValueError, match=r'\.pkl or \.pickle'):
        DumpBEVSegPredictions(out_file_path='predictions.json')
    dump = DumpBEVSegPredictions(out_file_path='p.pkl')
    label = np.zeros((14, 4, 5), bool)
    label[3, 1, 2] = True
    from mmengine.structures import PixelData
    dump.process({}, [dict(img_path='a.jpg', pred_bev_seg=PixelData(label=torch.from_numpy(label)))])
    assert dump.results[0]['pred_label_shape'] == (14, 4, 5)
    assert np.unpackbits(dump.results[0]['pred_label'], count=label.size).reshape(label.shape).sum() == 1
