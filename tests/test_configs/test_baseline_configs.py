"""The baseline configs: the paper's weights, no conjoint rotation, and the method's data and schedule per ratio."""
from pathlib import Path

import pytest
from mmengine.config import Config

REPO_ROOT = Path(__file__).resolve().parents[2]
METHODS = ('mean-teacher', 'pi-model', 'cps', 'unimatch')
RATIOS = ('0.05', '0.1', '0.2', '0.4')
# The paper's consistency weights.
WEIGHTS = {'mean-teacher': 2e-3, 'pi-model': 5e-3, 'cps': 1e-3, 'unimatch': 1e-3}


def load(path: str) -> Config:
    return Config.fromfile(str(REPO_ROOT / path))


def nuscenes_config(method: str, ratio: str) -> Config:
    return load(f'configs/baselines/{method}_pon_r50-fpn_8xb4-25e_semi-{ratio}-nus-bevseg.py')


def cpu_config(method: str) -> Config:
    return load(f'configs/baselines/{method}_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')


SEGMENTOR_PARTS = ('backbone', 'neck', 'view_transformer', 'decoder', 'head', 'data_preprocessor', 'test_cfg')


def segmentor_of(cfg: Config) -> dict:
    """The BEVSegmentor parts: nested under ``segmentor`` or, for BEVSegmentor subclasses, the model's own."""
    model = cfg.model.get('segmentor', cfg.model)
    return {part: model[part] for part in SEGMENTOR_PARTS}


def consistency_weight(cfg: Config) -> float:
    model = cfg.model
    loss = {
        'SemiBEVSegmentor': 'seg_consistency_loss',
        'PiModelSegmentor': 'consistency_loss',
        'CPSSegmentor': 'pseudo_label_loss',
        'UniMatchSegmentor': 'pseudo_label_loss'
    }[model.type]
    return model[loss].loss_weight


def same_training_data(cfg: Config, reference: Config) -> None:
    datasets = cfg.train_dataloader.dataset.datasets
    reference_datasets = reference.train_dataloader.dataset.datasets
    assert [d.ann_file for d in datasets] == [d.ann_file for d in reference_datasets]
    assert [d.data_root for d in datasets] == [d.data_root for d in reference_datasets]
    assert cfg.train_dataloader.sampler == reference.train_dataloader.sampler
    assert cfg.train_dataloader.batch_size == reference.train_dataloader.batch_size
    assert cfg.val_dataloader.dataset.ann_file == reference.val_dataloader.dataset.ann_file
    for dataset in datasets:
        assert 'ConjointRotation' not in [transform['type'] for transform in dataset.pipeline]
        assert [t for t in dataset.pipeline if t['type'] == 'Resize3D'] == \
            [t for t in reference_datasets[0].pipeline if t['type'] == 'Resize3D']


@pytest.mark.parametrize('ratio', RATIOS)
@pytest.mark.parametrize('method', METHODS)
def test_nuscenes_baselines_use_the_methods_data_and_schedule_and_the_papers_weights(method: str, ratio: str) -> None:
    cfg = nuscenes_config(method, ratio)
    reference = load(f'configs/semibevseg/semibevseg_pon_r50-fpn_8xb4-25e_semi-{ratio}-nus-bevseg.py')
    same_training_data(cfg, reference)
    assert f'labeled-{ratio}.json' in cfg.train_dataloader.dataset.datasets[0].ann_file
    assert cfg.train_cfg == reference.train_cfg and cfg.param_scheduler == reference.param_scheduler
    assert cfg.optim_wrapper == reference.optim_wrapper
    assert cfg.default_hooks.checkpoint.interval == reference.default_hooks.checkpoint.interval
    assert consistency_weight(cfg) == WEIGHTS[method]
    # The PON view transformer and model of the method.
    assert segmentor_of(cfg) == segmentor_of(reference)


@pytest.mark.parametrize('method', METHODS)
def test_each_method_is_evaluated_the_way_its_networks_allow(method: str) -> None:
    cfg = nuscenes_config(method, '0.1')
    if method == 'mean-teacher':
        assert cfg.model.type == 'SemiBEVSegmentor' and cfg.model.feature_consistency_loss is None
        assert [hook['type'] for hook in cfg.custom_hooks] == ['EMAWarmupMeanTeacherHook']
        assert cfg.val_cfg.type == 'mmdet.TeacherStudentValLoop'
        assert cfg.default_hooks.checkpoint.save_best == 'teacher/mIoU'
    else:
        assert cfg.custom_hooks == [] and cfg.val_cfg == dict(type='ValLoop')
        assert cfg.default_hooks.checkpoint.save_best == 'mIoU'
    if method == 'cps':
        assert cfg.model.semi_test_cfg.predict_on == 'network_1'
        assert cfg.model.pseudo_label_loss.threshold == 0.5
    if method == 'unimatch':
        assert cfg.model.pseudo_label_loss.confidence_threshold == 0.95
        assert tuple(cfg.model.stream_weights) == (0.25, 0.25, 0.5)
        # Strong views keep the image-to-BEV geometry: photometric perturbations only.
        assert {p['type']
                for p in cfg.model.strong_perturbations} == {
                    'ColourJitterPerturbation', 'RandomGrayscalePerturbation', 'GaussianBlurPerturbation',
                    'RandomErasingPerturbation'
                }


@pytest.mark.parametrize('method', METHODS)
def test_cpu_baselines_share_the_cpu_methods_model_data_and_schedule(method: str) -> None:
    cfg = cpu_config(method)
    reference = load('configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py')
    same_training_data(cfg, reference)
    assert cfg.train_cfg == reference.train_cfg and cfg.param_scheduler == reference.param_scheduler
    assert cfg.optim_wrapper == reference.optim_wrapper and cfg.randomness == reference.randomness
    assert segmentor_of(cfg) == segmentor_of(reference)
    assert segmentor_of(cfg)['backbone'].depth == 18
    assert consistency_weight(cfg) == WEIGHTS[method]
    nuscenes = nuscenes_config(method, '0.1')
    # The method part is the nuScenes config's, only the segmentor is the CPU one.
    ignored = {'segmentor', *SEGMENTOR_PARTS}
    assert {k: v for k, v in cfg.model.items() if k not in ignored} == \
        {k: v for k, v in nuscenes.model.items() if k not in ignored}
    assert cfg.val_cfg == nuscenes.val_cfg
    # Mean Teacher keeps the CPU method's EMA hook (its decay suits the short schedule); the others have none.
    assert cfg.custom_hooks == (reference.custom_hooks if method == 'mean-teacher' else [])
