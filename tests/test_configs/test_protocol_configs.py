"""configs/experiments/protocol/: every method at equal iterations, labeled images, input and evaluation."""
import os.path as osp

import pytest
from mmengine.config import Config

from projects.SemiBEVSeg.semibevseg.experiments import PROTOCOL_METHODS
from projects.SemiBEVSeg.semibevseg.models.view_transformers.pon_view_transformer import pon_pyramid_layout
from projects.SemiBEVSeg.semibevseg.structures import BEVGrid

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
RATIOS = (0.05, 0.1)


def _config(method: str, ratio: float) -> Config:
    return Config.fromfile(PROTOCOL_METHODS[method].config_path(ratio, REPO_ROOT))


def _segmentor(cfg: Config) -> dict:
    return cfg.model.segmentor if cfg.model.type == 'SemiBEVSegmentor' else cfg.model


def _labeled(cfg: Config) -> dict:
    dataset = cfg.train_dataloader.dataset
    return dataset.datasets[0] if dataset.type == 'LabeledUnlabeledDataset' else dataset


def _labeled_per_iteration(cfg: Config) -> float:
    if cfg.train_dataloader.dataset.type == 'LabeledUnlabeledDataset':
        ratio = cfg.train_dataloader.sampler.source_ratio
        return cfg.train_dataloader.batch_size * ratio[0] / sum(ratio)
    return cfg.train_dataloader.batch_size


@pytest.mark.parametrize('ratio', RATIOS)
def test_methods_differ_only_in_their_delta(ratio: float) -> None:
    configs = {name: _config(name, ratio) for name in PROTOCOL_METHODS}
    reference = configs['sup-only']
    for name, cfg in configs.items():
        assert cfg.train_cfg.max_iters == reference.train_cfg.max_iters, name
        assert cfg.train_cfg.val_interval == reference.train_cfg.val_interval, name
        assert cfg.param_scheduler == reference.param_scheduler, name
        assert _labeled_per_iteration(cfg) == 2, name
        assert _labeled(cfg).ann_file == f'semibevseg_infos_train_labeled-{ratio:g}.json', name
        assert cfg.val_dataloader.dataset.ann_file == 'semibevseg_infos_val.json', name
        assert cfg.test_dataloader.dataset.ann_file == 'semibevseg_infos_test.json', name
        assert 'indices' not in cfg.test_dataloader.dataset, name  # the final numbers: every test image
        assert cfg.val_dataloader.dataset.indices == reference.val_dataloader.dataset.indices, name
        segmentor = _segmentor(cfg)
        for part in ('backbone', 'neck', 'view_transformer', 'decoder', 'head'):
            assert segmentor[part] == reference.model[part], (name, part)
        # float32 on every machine (the CPU configs' 'auto' would give bfloat16 on AMX machines only).
        assert cfg.optim_wrapper == reference.optim_wrapper and cfg.optim_wrapper.dtype == 'float32', name
        if cfg.model.type == 'SemiBEVSegmentor':
            assert cfg.model.semi_test_cfg.predict_on == 'teacher', name  # Mean Teachers are tested on the teacher
            assert cfg.default_hooks.checkpoint.save_best == 'teacher/mIoU', name
            unlabeled = cfg.train_dataloader.dataset.datasets[1]
            assert unlabeled.ann_file == f'semibevseg_infos_train_unlabeled-{ratio:g}.json', name
        else:
            assert cfg.default_hooks.checkpoint.save_best == 'mIoU', name


def test_conjoint_rotation_where_the_method_has_it_and_the_same_one() -> None:

    def rotation(cfg: Config, index: int = 0) -> list:
        dataset = cfg.train_dataloader.dataset
        pipeline = (dataset.datasets[index] if dataset.type == 'LabeledUnlabeledDataset' else dataset).pipeline
        return [(position, step) for position, step in enumerate(pipeline) if step.type == 'ConjointRotation']

    configs = {name: _config(name, 0.1) for name in PROTOCOL_METHODS}
    assert rotation(configs['sup-only']) == [] and rotation(configs['mean-teacher']) == []
    assert rotation(configs['mean-teacher'], 1) == []
    assert rotation(configs['semibevseg']) and rotation(configs['semibevseg'], 1) == rotation(configs['semibevseg'])
    assert rotation(configs['sup-only-cr']) == rotation(configs['semibevseg'])
    assert configs['mean-teacher'].model.feature_consistency_loss is None
    assert configs['semibevseg'].model.feature_consistency_loss is not None
    assert rotation(configs['semibevseg-normalised']) == rotation(configs['semibevseg'])
    # Before the resize, as in the method's config (the paper's order).
    for name in ('semibevseg', 'sup-only-cr'):
        dataset = configs[name].train_dataloader.dataset
        pipeline = (dataset.datasets[0] if dataset.type == 'LabeledUnlabeledDataset' else dataset).pipeline
        ((position, _), ) = rotation(configs[name])
        assert pipeline[position + 1].type == 'Resize3D', name


def test_rotation_diagnostic_yaws_every_validation_image_as_cr_trains_and_never_reads_test_scenes() -> None:
    diagnostics = osp.join(REPO_ROOT, 'configs', 'experiments', 'protocol', 'diagnostics')
    plain = Config.fromfile(osp.join(diagnostics, 'pon_r18-fpn_protocol_val-scenes-synthetic-3way.py'))
    rotated = Config.fromfile(osp.join(diagnostics, 'pon_r18-fpn_protocol_val-scenes-rotated-synthetic-3way.py'))
    cr = _config('sup-only-cr', 0.1)
    for cfg in (plain, rotated):
        dataset = cfg.test_dataloader.dataset
        assert dataset.ann_file == 'semibevseg_infos_val.json' and 'indices' not in dataset  # all 720 images
        assert cfg.model == cr.model and cfg.randomness == cr.randomness
    assert plain.test_dataloader.dataset.pipeline == cr.test_dataloader.dataset.pipeline
    (cr_rotation, ) = [step for step in cr.train_dataloader.dataset.pipeline if step.type == 'ConjointRotation']
    assert [step for step in rotated.test_dataloader.dataset.pipeline
            if step.type != 'ConjointRotation'] == plain.test_dataloader.dataset.pipeline
    types = [step.type for step in rotated.test_dataloader.dataset.pipeline]
    rotation = rotated.test_dataloader.dataset.pipeline[types.index('ConjointRotation')]
    assert types[types.index('ConjointRotation') + 1] == 'Resize3D'
    assert rotation == dict(cr_rotation, prob=1.0)


def test_the_normalised_method_is_semibevseg_with_gradient_matched_consistency_weights() -> None:
    for ratio in (0.05, 0.1):
        normalised, paper = _config('semibevseg-normalised', ratio), _config('semibevseg', ratio)
        assert (paper.model.seg_consistency_loss.loss_weight,
                paper.model.feature_consistency_loss.loss_weight) == (2e-3, 2e-4)
        assert normalised.model.pop('seg_consistency_loss') == dict(
            paper.model.pop('seg_consistency_loss'), loss_weight=4.4)
        assert normalised.model.pop('feature_consistency_loss') == dict(
            paper.model.pop('feature_consistency_loss'), loss_weight=0.01)
        assert normalised.model == paper.model
        assert normalised.train_dataloader == paper.train_dataloader


def test_input_size_and_focal_length_keep_the_pon_pyramid_valid() -> None:
    cfg = _config('sup-only', 0.1)
    resize = next(step for step in cfg.train_dataloader.dataset.pipeline if step.type == 'Resize3D')
    width, height = resize.scale
    assert width / height == pytest.approx(1600 / 900)  # isotropic from the 1600 x 900 cameras
    vt = cfg.model.view_transformer
    assert vt.reference_focal_length == pytest.approx(630.0 * width / 800)
    grid = BEVGrid(**dict(vt.bev_grid, resolution=vt.feature_resolution))
    layout = pon_pyramid_layout(grid, vt.strides, vt.reference_focal_length, vt.y_range)
    assert [level.stride for level in layout] == [8, 16, 32, 64, 128]
    assert layout[0].z_max == 50.0 and layout[-1].z_min == 1.0
    # Finest (farthest) level first; each band starts where the next, nearer one ends.
    assert all(farther.z_min == nearer.z_max for farther, nearer in zip(layout[:-1], layout[1:]))


@pytest.mark.parametrize('ratio', RATIOS)
def test_every_method_trains_with_the_cpu_configs_optimiser(ratio: float) -> None:
    """Fused Adam, the CPU configs' (the same for every method: the grid compares methods, not optimisers)."""
    cpu_config = Config.fromfile(osp.join(REPO_ROOT, 'configs/pon/pon_r18-fpn_1xb2-2k_synthetic-nus-bevseg.py'))
    assert cpu_config.optim_wrapper.optimizer == dict(type='Adam', lr=1e-3, fused=True)
    for method in PROTOCOL_METHODS:
        assert _config(method, ratio).optim_wrapper.optimizer == cpu_config.optim_wrapper.optimizer, method


def test_the_ema_control_averages_sup_only_cr_as_the_semi_methods_ramp_their_teacher() -> None:
    """After n iterations the control's average is the teacher of a Mean-Teacher run whose student took the
    same weights one iteration later (mmengine's first update copies; the teacher starts as the student)."""
    import torch
    from mmengine.registry import HOOKS, MODELS

    from projects.SemiBEVSeg.semibevseg.engine import EMAWarmupMeanTeacherHook
    for ratio in RATIOS:
        control, cr = _config('sup-only-cr-ema', ratio), _config('sup-only-cr', ratio)
        (average, ) = control.pop('custom_hooks')
        assert control.to_dict() == cr.to_dict()
    (teacher_hook, ) = _config('semibevseg', 0.1).custom_hooks
    assert average.type == 'EMAHook' and average.get('begin_iter', 0) == 0
    teacher_ramp = EMAWarmupMeanTeacherHook(**{key: value for key, value in teacher_hook.items() if key != 'type'})

    torch.manual_seed(0)
    network = torch.nn.Sequential(torch.nn.Linear(3, 2), torch.nn.BatchNorm1d(2))
    pair = torch.nn.Module()
    pair.student, pair.teacher = torch.nn.Sequential(torch.nn.Linear(3, 2), torch.nn.BatchNorm1d(2)), None
    ema = MODELS.build(HOOKS.build(average).ema_cfg, default_args=dict(model=network))  # as EMAHook.before_run
    for iteration in range(1, 251):  # past the ramp's end (~100 updates at alpha_max 0.99)
        with torch.no_grad():
            for tensor in network.state_dict().values():
                if tensor.dtype.is_floating_point:
                    tensor.copy_(torch.randn_like(tensor))
        network(torch.randn(4, 3))  # BatchNorm statistics: buffers are averaged as the teacher's
        ema.update_parameters(network)
        pair.student.load_state_dict(network.state_dict())
        if iteration == 1:
            pair.teacher = torch.nn.Sequential(torch.nn.Linear(3, 2), torch.nn.BatchNorm1d(2))
            pair.teacher.load_state_dict(network.state_dict())
        else:
            teacher_ramp.momentum_update(pair, 1.0 - teacher_ramp.decay(iteration - 1))
        for name, tensor in ema.module.state_dict().items():
            if tensor.dtype.is_floating_point:
                torch.testing.assert_close(tensor, pair.teacher.state_dict()[name], msg=f'{name} at {iteration}')
