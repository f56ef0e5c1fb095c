"""The Semi-BEVseg configs: each parses, builds, and differs from the method only where it says it does."""
import glob
import os.path as osp

import pytest
from mmdet3d.registry import HOOKS, MODELS, TRANSFORMS
from mmengine.registry import init_default_scope

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
from projects.SemiBEVSeg.semibevseg.engine import load_config

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
CONFIG_DIR = osp.join(REPO_ROOT, 'configs', 'semibevseg')
MAIN = osp.join(CONFIG_DIR, 'semibevseg_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py')
# Every config, not the fragments it is composed of (_base_/: the method without its label ratio).
CONFIGS = sorted(path for path in glob.glob(osp.join(CONFIG_DIR, '**', '*.py'), recursive=True) if '_base_' not in path)
# Unlabeled images of the PON nuScenes train split per label ratio (698 scenes x int(40 p) keyframes x 6
# cameras labeled, of 168,048 images).
NUM_UNLABELED = {'0.025': 163860, '0.05': 159672, '0.1': 151296, '0.2': 134544, '0.4': 101040, '0.5': 84288}
TINY_SEGMENTOR_DELTA = dict(
    backbone=dict(depth=18, bn_checkpoint=None),
    neck=dict(in_channels=[128, 256, 512], out_channels=32),
    view_transformer=dict(in_channels=32, out_channels=16, num_groups=4),
    decoder=dict(in_channels=16, channels=16, num_blocks=(1, 1), norm_cfg=dict(type='GN', num_groups=4)),
    head=dict(in_channels=32))

COMPONENT_RATIOS = ('0.05', '0.1', '0.2', '0.4')
PAPER_COMPONENT_ROWS = ('sc', 'sc-fc', 'cr', 'sc-cr')
ALPHA_SWEEP = (15, 25, 45, 55)  # 35 deg is the method's own config
TWENTY_PERCENT_ROWS = ('border-zero', 'border-reflect', 'aug-cutout', 'aug-randomerasing', 'aug-bevrotate',
                       'aug-bevflip', 'pert-colourjitter', 'pert-flip-colourjitter', 'pert-colourjitter-nofc',
                       'pert-flip-colourjitter-nofc') + tuple(f'alpha{alpha}' for alpha in ALPHA_SWEEP)


def step_of(pipeline: list, step_type: str) -> dict:
    """The one pipeline step of ``step_type`` (the configs select steps by type, not by position)."""
    (step, ) = [step for step in pipeline if step['type'] == step_type]
    return step


def relative(path: str) -> str:
    return osp.relpath(path, REPO_ROOT)


def test_every_label_ratio_and_the_ablations_are_there() -> None:
    names = {osp.basename(path) for path in CONFIGS}
    for ratio in NUM_UNLABELED:
        assert f'semibevseg_pon_r50-fpn_8xb4-25e_semi-{ratio}-nus-bevseg.py' in names
    for tag in ('sc', 'fc', 'cr', 'sc-fc', 'sc-cr', 'fc-cr', 'border-zero', 'border-reflect', 'aug-cutout',
                'aug-randomerasing', 'aug-bevrotate', 'aug-bevflip', 'pert-colourjitter', 'pert-flip-colourjitter'):
        assert f'semibevseg-{tag}_pon_r50-fpn_8xb4-25e_semi-0.1-nus-bevseg.py' in names
    # The paper's component rows at its four ratios; its other ablations (and the alpha_max sweep) at 20 %.
    for ratio in COMPONENT_RATIOS:
        for tag in PAPER_COMPONENT_ROWS:
            assert f'semibevseg-{tag}_pon_r50-fpn_8xb4-25e_semi-{ratio}-nus-bevseg.py' in names
    for tag in TWENTY_PERCENT_ROWS:
        assert f'semibevseg-{tag}_pon_r50-fpn_8xb4-25e_semi-0.2-nus-bevseg.py' in names


@pytest.mark.parametrize('path', CONFIGS, ids=relative)
def test_config_builds_its_pipelines_and_semi_model(path: str) -> None:
    cfg = load_config(path)
    init_default_scope(cfg.default_scope)
    loader = cfg.train_dataloader
    assert loader.sampler.type == 'mmdet.MultiSourceSampler' and loader.sampler.source_ratio == [1, 1]
    assert loader.batch_size == loader.sampler.batch_size and loader.batch_size % 2 == 0
    labeled, unlabeled = loader.dataset.datasets
    assert labeled.with_label and not unlabeled.with_label
    assert 'labeled-' in labeled.ann_file and 'unlabeled-' in unlabeled.ann_file
    assert labeled.ann_file.replace('labeled-', 'unlabeled-') == unlabeled.ann_file
    for dataset in (labeled, unlabeled, cfg.val_dataloader.dataset):
        for step in dataset.pipeline:
            TRANSFORMS.build(step)
    assert cfg.val_cfg.type == 'mmdet.TeacherStudentValLoop'
    assert cfg.default_hooks.checkpoint.save_best == 'teacher/mIoU'
    # The reference's ramp up to 0.999; the CPU-sized synthetic schedule scales the EMA horizon down with it.
    (hook, ) = cfg.custom_hooks
    assert hook.type == 'EMAWarmupMeanTeacherHook' and hook.interval == 1 and not hook.skip_buffer
    assert hook.max_decay == (0.99 if 'synthetic' in path else 0.999)
    HOOKS.build(hook)
    # Every semi-supervised switch is exercised at toy width; the real R50 builds in its own test.
    cfg.merge_from_dict(dict(model=dict(segmentor=TINY_SEGMENTOR_DELTA)))
    model = MODELS.build(cfg.model)
    assert type(model).__name__ == 'SemiBEVSegmentor'


@pytest.mark.parametrize('ratio', sorted(NUM_UNLABELED))
def test_schedule_is_25_epochs_over_the_unlabeled_set(ratio: str) -> None:
    cfg = load_config(osp.join(CONFIG_DIR, f'semibevseg_pon_r50-fpn_8xb4-25e_semi-{ratio}-nus-bevseg.py'))
    # Paper setup: 8 GPUs, half of each per-GPU batch unlabeled.
    global_unlabeled_batch = 8 * cfg.train_dataloader.batch_size // 2
    iters_per_epoch = -(-NUM_UNLABELED[ratio] // global_unlabeled_batch)
    assert cfg.train_cfg.max_iters == 25 * iters_per_epoch
    assert cfg.train_cfg.val_interval == iters_per_epoch == cfg.default_hooks.checkpoint.interval
    (scheduler, ) = cfg.param_scheduler
    assert scheduler.milestones == [15 * iters_per_epoch] and scheduler.gamma == 0.5
    assert scheduler.end == cfg.train_cfg.max_iters and not scheduler.by_epoch
    assert cfg.optim_wrapper.optimizer.type == 'Adam' and cfg.optim_wrapper.optimizer.lr == 1e-4
    assert f'-{ratio}.json' in cfg.train_dataloader.dataset.datasets[0].ann_file


def test_the_method_is_what_the_paper_says() -> None:
    cfg = load_config(MAIN)
    model = cfg.model
    assert model.seg_consistency_loss.loss_weight == 2e-3 and model.feature_consistency_loss.loss_weight == 2e-4
    assert [p.type for p in model.perturbations] == ['HorizontalFlipPerturbation']
    assert model.bev_augmentation is None and model.semi_test_cfg.predict_on == 'teacher'
    for dataset in cfg.train_dataloader.dataset.datasets:
        rotation = step_of(dataset.pipeline, 'ConjointRotation')
        assert (rotation.alpha_max, rotation.prob, rotation.border_mode) == (35.0, 0.5, 'replicate')
        # Before the resize, as in the paper: the warp runs on the 1600 x 900 image with its own K.
        assert [step['type'] for step in dataset.pipeline
                ] == ['LoadBEVImage', 'LoadBEVLabel', 'ConjointRotation', 'Resize3D', 'PackBEVSegInputs']
        pack = step_of(dataset.pipeline, 'PackBEVSegInputs')
        assert {'conjoint_rotation_homography', 'conjoint_rotation_img_shape', 'img_shape'} <= set(pack.meta_keys)


@pytest.mark.parametrize('path', CONFIGS, ids=relative)
def test_conjoint_rotation_runs_before_the_resize(path: str) -> None:
    for dataset in load_config(path).train_dataloader.dataset.datasets:
        types = [step['type'] for step in dataset.pipeline]
        # Where an ablation replaces the rotation, its replacement takes the rotation's place.
        augmentation = 'ConjointRotation' if 'ConjointRotation' in types else 'RandomApply'
        assert types.index(augmentation) == types.index('Resize3D') - 1
        assert types.count('Resize3D') == 1


def test_a_child_changes_the_rotation_by_name_in_both_datasets() -> None:
    cfg = ablation('alpha25', '0.2')
    assert cfg.conjoint_rotation == dict(method('0.2').conjoint_rotation, alpha_max=25.0)
    for dataset in cfg.train_dataloader.dataset.datasets:
        assert step_of(dataset.pipeline, 'ConjointRotation') == cfg.conjoint_rotation


def ablation(tag: str, ratio: str = '0.1'):
    return load_config(
        osp.join(CONFIG_DIR, 'ablations', f'semibevseg-{tag}_pon_r50-fpn_8xb4-25e_semi-{ratio}-nus-bevseg.py'))


def method(ratio: str):
    return load_config(osp.join(CONFIG_DIR, f'semibevseg_pon_r50-fpn_8xb4-25e_semi-{ratio}-nus-bevseg.py'))


COMPONENT_ROWS = [('sc', True, False, False), ('fc', False, True, False), ('cr', False, False, True),
                  ('sc-fc', True, True, False), ('sc-cr', True, False, True), ('fc-cr', False, True, True),
                  ('suponly', False, False, False)]


@pytest.mark.parametrize(
    'tag, seg, feature, rotation, ratio',
    [(*row, ratio) for ratio in COMPONENT_RATIOS
     for row in COMPONENT_ROWS if ratio == '0.1' or row[0] in PAPER_COMPONENT_ROWS])  # fc, fc-cr, suponly: 10 % extras
def test_component_ablation_rows_switch_exactly_their_components(tag, seg, feature, rotation, ratio) -> None:
    cfg, reference = ablation(tag, ratio), method(ratio)
    assert (cfg.model.seg_consistency_loss is not None) == seg
    assert (cfg.model.feature_consistency_loss is not None) == feature
    for dataset in cfg.train_dataloader.dataset.datasets:
        assert step_of(dataset.pipeline, 'ConjointRotation').prob == (0.5 if rotation else 0.0)
        assert f'-{ratio}.json' in dataset.ann_file
    # Everything else is the method at that ratio: its schedule, EMA hook and network.
    assert cfg.train_cfg == reference.train_cfg and cfg.param_scheduler == reference.param_scheduler
    assert cfg.custom_hooks == reference.custom_hooks and cfg.model.segmentor == reference.model.segmentor
    assert cfg.model.perturbations == reference.model.perturbations


def test_twenty_percent_rows_change_only_their_part() -> None:
    reference = method('0.2')
    reference_rotation = step_of(reference.train_dataloader.dataset.datasets[0].pipeline, 'ConjointRotation')
    for tag in TWENTY_PERCENT_ROWS:
        cfg = ablation(tag, '0.2')
        assert cfg.train_cfg == reference.train_cfg and cfg.param_scheduler == reference.param_scheduler
        assert cfg.custom_hooks == reference.custom_hooks and cfg.model.segmentor == reference.model.segmentor
        pipelines = [d.pipeline for d in cfg.train_dataloader.dataset.datasets]
        assert [d.ann_file for d in cfg.train_dataloader.dataset.datasets
                ] == [d.ann_file for d in reference.train_dataloader.dataset.datasets]
        for pipeline in pipelines:  # the untouched steps stay as they were, in their order
            assert [step['type'] for step in pipeline if step['type'] not in ('ConjointRotation', 'RandomApply')] \
                == ['LoadBEVImage', 'LoadBEVLabel', 'Resize3D', 'PackBEVSegInputs']
        if tag.startswith('border-'):
            for pipeline in pipelines:
                rotation = step_of(pipeline, 'ConjointRotation')
                assert rotation == dict(reference_rotation, border_mode=tag[len('border-'):])
        elif tag.startswith('alpha'):
            for pipeline in pipelines:
                rotation = step_of(pipeline, 'ConjointRotation')
                assert rotation == dict(reference_rotation, alpha_max=float(tag[len('alpha'):]))
        elif tag in ('aug-cutout', 'aug-randomerasing'):
            inner = {'aug-cutout': 'mmdet.CutOut', 'aug-randomerasing': 'mmdet.RandomErasing'}[tag]
            for pipeline in pipelines:
                assert 'ConjointRotation' not in [step['type'] for step in pipeline]
                assert step_of(pipeline, 'RandomApply').transforms[0].type == inner
        elif tag.startswith('aug-bev'):
            assert cfg.model.bev_augmentation.type == 'BEVSpaceAugmentation'
            assert all(step_of(p, 'ConjointRotation').prob == 0.0 for p in pipelines)
        else:  # perturbations, with and without L_fc
            types = [p.type for p in cfg.model.perturbations]
            assert types == (['ColourJitterPerturbation'] if tag.startswith('pert-colourjitter') else
                             ['HorizontalFlipPerturbation', 'ColourJitterPerturbation'])
            assert (cfg.model.feature_consistency_loss is None) == tag.endswith('-nofc')
            assert cfg.model.seg_consistency_loss == reference.model.seg_consistency_loss
            assert all(step_of(p, 'ConjointRotation') == reference_rotation for p in pipelines)


def test_comparison_rows_replace_only_their_part() -> None:
    main = load_config(MAIN)
    for tag, mode in (('border-zero', 'zero'), ('border-reflect', 'reflect')):
        for dataset in ablation(tag).train_dataloader.dataset.datasets:
            rotation = step_of(dataset.pipeline, 'ConjointRotation')
            assert rotation.border_mode == mode and rotation.prob == 0.5
    for tag, inner in (('aug-cutout', 'mmdet.CutOut'), ('aug-randomerasing', 'mmdet.RandomErasing')):
        for dataset in ablation(tag).train_dataloader.dataset.datasets:
            assert 'ConjointRotation' not in [step['type'] for step in dataset.pipeline]
            replacement = step_of(dataset.pipeline, 'RandomApply')
            assert replacement.prob == 0.5 and replacement.transforms[0].type == inner
    for tag, key in (('aug-bevrotate', 'rotate_range'), ('aug-bevflip', 'flip_prob')):
        cfg = ablation(tag)
        assert cfg.model.bev_augmentation.type == 'BEVSpaceAugmentation' and cfg.model.bev_augmentation[key] > 0
        assert all(step_of(d.pipeline, 'ConjointRotation').prob == 0.0 for d in cfg.train_dataloader.dataset.datasets)
    assert [p.type for p in ablation('pert-colourjitter').model.perturbations] == ['ColourJitterPerturbation']
    assert [p.type for p in ablation('pert-flip-colourjitter').model.perturbations
            ] == ['HorizontalFlipPerturbation', 'ColourJitterPerturbation']
    for tag in ('aug-cutout', 'pert-colourjitter', 'border-zero'):
        cfg = ablation(tag)
        assert cfg.model.segmentor == main.model.segmentor and cfg.train_cfg == main.train_cfg


def test_real_r50_segmentor_of_the_method_builds_twice() -> None:
    cfg = load_config(MAIN)
    init_default_scope(cfg.default_scope)
    cfg.model.segmentor.backbone.bn_checkpoint = None  # no ImageNet file in the test environment
    model = MODELS.build(cfg.model)
    student = sum(p.numel() for p in model.student.parameters())
    assert student == sum(p.numel() for p in model.teacher.parameters()) and student > 20e6
    assert not any(p.requires_grad for p in model.teacher.parameters())
