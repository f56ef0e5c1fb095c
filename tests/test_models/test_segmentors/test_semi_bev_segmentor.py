"""SemiBEVSegmentor: who sees which view and K, what is detached, the EMA, the losses and checkpoints."""
import copy

import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample
from mmdet3d.utils import register_all_modules
from mmdet.engine.hooks import MeanTeacherHook
from mmengine.hooks import Hook
from mmengine.runner import load_checkpoint
from mmengine.structures import PixelData
from torch import nn

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)
from projects.SemiBEVSeg.semibevseg.structures import flip_bev

HEIGHT, WIDTH = 128, 256
# cx far from W / 2, so that a K mix-up between the views changes the BEV output.
K = np.array([[200.0, 0.0, 101.0], [0.0, 190.0, 60.0], [0.0, 0.0, 1.0]])


def tiny_segmentor_cfg() -> dict:
    """The PON architecture at toy width (ResNet-18, 32-channel FPN, 16-channel BEV feature)."""
    return dict(
        type='BEVSegmentor',
        backbone=dict(type='GroupNormResNet', depth=18, out_indices=(1, 2, 3), norm_eval=False),
        neck=dict(
            type='mmdet.FPN',
            in_channels=[128, 256, 512],
            out_channels=32,
            start_level=0,
            add_extra_convs='on_input',
            relu_before_extra_convs=True,
            num_outs=5),
        view_transformer=dict(
            type='PONViewTransformer', in_channels=32, out_channels=16, num_groups=4, reference_focal_length=200.0),
        decoder=dict(
            type='PONTopDownDecoder',
            in_channels=16,
            channels=16,
            num_blocks=(1, 1),
            norm_cfg=dict(type='GN', num_groups=4)),
        head=dict(type='DiceBEVHead', in_channels=32))


def semi_cfg(**overrides) -> dict:
    cfg = dict(
        type='SemiBEVSegmentor',
        segmentor=tiny_segmentor_cfg(),
        data_preprocessor=dict(
            type='Det3DDataPreprocessor',
            mean=[123.675, 116.28, 103.53],
            std=[58.395, 57.12, 57.375],
            bgr_to_rgb=True,
            pad_size_divisor=1))
    cfg.update(overrides)
    return cfg


def build(**overrides) -> nn.Module:
    register_all_modules(init_default_scope=True)
    torch.manual_seed(0)
    model = MODELS.build(semi_cfg(**overrides))
    model.init_weights()
    # A trained teacher differs from the student; make it so here (MeanTeacherHook copies at iter 0).
    with torch.no_grad():
        for param in model.teacher.parameters():
            param.add_(0.01 * torch.randn_like(param))
    return model


def make_batch(labeled=(True, True, False, False), seed: int = 0, imgs=None) -> dict:
    generator = torch.Generator().manual_seed(seed)
    samples = []
    for index, is_labeled in enumerate(labeled):
        sample = Det3DDataSample(
            metainfo=dict(
                cam2img=(K * [[1 + 0.05 * index], [1], [1]]).tolist(),
                img_shape=(HEIGHT, WIDTH),
                ori_shape=(HEIGHT, WIDTH),
                img_path=f'img_{index}.jpg',
                is_labeled=is_labeled))
        if is_labeled:
            sample.gt_bev_seg = PixelData(
                label=torch.rand(14, 196, 200, generator=generator) > 0.7,
                valid=torch.rand(1, 196, 200, generator=generator) > 0.2)
        samples.append(sample)
    if imgs is None:
        imgs = [torch.randint(0, 256, (3, HEIGHT, WIDTH), dtype=torch.uint8, generator=generator) for _ in labeled]
    return dict(inputs=dict(img=imgs), data_samples=samples)


def record_calls(module: nn.Module, method: str) -> list:
    """Wrap a real method so that its inputs and outputs are kept (the method still runs)."""
    calls, original = [], getattr(module, method)

    def recorded(*args):
        output = original(*args)
        calls.append(dict(args=args, output=output, grad_enabled=torch.is_grad_enabled()))
        return output

    setattr(module, method, recorded)
    return calls


@pytest.fixture(scope='module')
def model() -> nn.Module:
    return build()


def test_teacher_and_student_come_from_one_config(model) -> None:
    assert type(model.teacher) is type(model.student)
    student_names = [name for name, _ in model.student.named_parameters()]
    assert student_names == [name for name, _ in model.teacher.named_parameters()]
    assert list(model.student.state_dict()) == list(model.teacher.state_dict())
    assert not any(param.requires_grad for param in model.teacher.parameters())
    assert all(param.requires_grad for param in model.student.parameters())
    model.train()
    assert model.student.training and not model.teacher.training
    assert model.semi_test_cfg['predict_on'] == 'teacher'


def test_teacher_sees_its_own_K_and_the_student_a_flipped_copy() -> None:
    model = build()
    model.train()
    data = model.data_preprocessor(make_batch(), training=True)
    original_K = [copy.deepcopy(sample.metainfo['cam2img']) for sample in data['data_samples']]
    imgs = data['inputs']['imgs'].clone()
    teacher_calls = record_calls(model.teacher, 'extract_bev_feature')
    student_calls = record_calls(model.student, 'extract_bev_feature')
    model(**data, mode='loss')
    assert len(teacher_calls) == 1 and len(student_calls) == 1
    teacher_imgs, teacher_K, _ = teacher_calls[0]['args']
    np.testing.assert_allclose(teacher_K.numpy(), np.array(original_K[2:]), rtol=1e-6)
    torch.testing.assert_close(teacher_imgs, imgs[2:])
    student_imgs, student_K, img_shape = student_calls[0]['args']
    assert img_shape == (HEIGHT, WIDTH)
    np.testing.assert_allclose(student_K[:2].numpy(), np.array(original_K[:2]), rtol=1e-6)
    flipped_K = np.array(original_K[2:])
    flipped_K[:, 0, 2] = WIDTH - flipped_K[:, 0, 2]
    np.testing.assert_allclose(student_K[2:].numpy(), flipped_K, rtol=1e-6)
    torch.testing.assert_close(student_imgs[:2], imgs[:2])
    torch.testing.assert_close(student_imgs[2:], imgs[2:].flip(-1))
    # Nothing was edited in place: the samples and the batch still hold the teacher's view.
    assert [sample.metainfo['cam2img'] for sample in data['data_samples']] == original_K
    torch.testing.assert_close(data['inputs']['imgs'], imgs)


def test_teacher_receives_no_gradient_and_builds_no_graph() -> None:
    model = build()
    model.train()
    teacher_calls = record_calls(model.teacher, 'extract_bev_feature')
    data = model.data_preprocessor(make_batch(labeled=(False, False)), training=True)
    losses = model(**data, mode='loss')
    assert set(losses) == {'loss_seg_consistency', 'loss_feature_consistency'}
    assert not teacher_calls[0]['grad_enabled'] and not teacher_calls[0]['output'].requires_grad
    sum(losses.values()).backward()
    assert all(param.grad is None for param in model.teacher.parameters())
    # The consistency losses alone train the student, through every part.
    for part in (model.student.backbone.conv1, model.student.view_transformer.levels[0].dense, model.student.decoder,
                 model.student.head.classifier):
        grads = [param.grad for param in part.parameters()]
        assert all(grad is not None for grad in grads) and sum(grad.abs().sum() for grad in grads) > 0


def test_loss_terms_and_their_switches() -> None:
    data = make_batch()
    model = build()
    model.train()
    losses = model(**model.data_preprocessor(copy.deepcopy(data), training=True), mode='loss')
    assert set(losses) == {'sup_loss_dice', 'loss_seg_consistency', 'loss_feature_consistency'}
    assert all(value.ndim == 0 and torch.isfinite(value) for value in losses.values())
    # The supervised term is the student head's Dice on the labeled half.
    labeled = model.data_preprocessor(make_batch(labeled=(True, True)), training=True)
    expected = model.student(**labeled, mode='loss')['loss_dice']
    torch.testing.assert_close(losses['sup_loss_dice'], expected)

    no_features = build(feature_consistency_loss=None)
    no_features.train()
    losses = no_features(**no_features.data_preprocessor(copy.deepcopy(data), training=True), mode='loss')
    assert set(losses) == {'sup_loss_dice', 'loss_seg_consistency'}

    sup_only = build(seg_consistency_loss=None, feature_consistency_loss=dict(type='mmdet.MSELoss', loss_weight=0.0))
    sup_only.train()
    teacher_calls = record_calls(sup_only.teacher, 'extract_bev_feature')
    losses = sup_only(**sup_only.data_preprocessor(copy.deepcopy(data), training=True), mode='loss')
    assert set(losses) == {'sup_loss_dice'} and not teacher_calls
    with pytest.raises(ValueError, match='nothing to learn from'):
        sup_only(**sup_only.data_preprocessor(make_batch(labeled=(False, False)), training=True), mode='loss')


def test_consistency_weights_are_lambda1_and_lambda2() -> None:
    model = build()
    model.train()
    calls = record_calls(model.student, 'decode_bev')
    teacher_features = record_calls(model.teacher, 'extract_bev_feature')
    teacher_logits = record_calls(model.teacher, 'decode_bev')
    student_features = record_calls(model.student, 'extract_bev_feature')
    losses = model(**model.data_preprocessor(make_batch(), training=True), mode='loss')
    student_probs = calls[0]['output'][2:].sigmoid()
    teacher_probs = flip_bev(teacher_logits[0]['output'].sigmoid())
    torch.testing.assert_close(losses['loss_seg_consistency'], 2e-3 * ((student_probs - teacher_probs)**2).mean())
    student_feature = student_features[0]['output'][2:]
    teacher_feature = flip_bev(teacher_features[0]['output'])
    torch.testing.assert_close(losses['loss_feature_consistency'],
                               2e-4 * ((student_feature - teacher_feature)**2).mean())


def make_flip_equivariant(segmentor: nn.Module) -> None:
    """Make a BEVSegmentor exactly flip-equivariant (strided ResNet convs never are).

    The image backbone and FPN weights are zeroed, leaving distinct per-channel FPN biases: every level
    becomes a symmetric constant map. Every remaining conv kernel is mirrored into a symmetric one, so
    view transformer (per-column, K-driven), decoder and head commute with the flip. The output still
    depends on K: the image's field of view is where the BEV feature is non-zero.
    """
    with torch.no_grad():
        for param in segmentor.backbone.parameters():
            param.zero_()
        for name, param in segmentor.neck.named_parameters():
            if name.endswith('bias'):
                param.copy_(torch.linspace(-1, 1, param.numel()))
            else:
                param.zero_()
        for module in list(segmentor.view_transformer.modules()) + list(
                segmentor.decoder.modules()) + [segmentor.head.classifier]:
            if isinstance(module, (nn.Conv2d, nn.ConvTranspose2d)):
                module.weight.copy_((module.weight + module.weight.flip(-1)) / 2)


def test_consistency_vanishes_for_equal_flip_equivariant_networks_on_a_symmetric_image() -> None:
    model = build()
    model.train()
    make_flip_equivariant(model.student)
    model.teacher.load_state_dict(model.student.state_dict())
    half = torch.randint(0, 256, (3, HEIGHT, WIDTH // 2), dtype=torch.uint8)
    symmetric = torch.cat([half, half.flip(-1)], -1)
    data = model.data_preprocessor(make_batch(labeled=(False, False), imgs=[symmetric, symmetric]), training=True)
    teacher_logits = record_calls(model.teacher, 'decode_bev')
    losses = model(**data, mode='loss')
    assert losses['loss_seg_consistency'].item() == pytest.approx(0.0, abs=1e-12)
    assert losses['loss_feature_consistency'].item() == pytest.approx(0.0, abs=1e-12)
    # The outputs are not mirror-symmetric themselves (cx != W / 2): without mapping the teacher into the
    # student's frame, or with the teacher's K given to the student, the loss would not vanish.
    teacher_probs = teacher_logits[0]['output'].sigmoid()
    assert ((teacher_probs - flip_bev(teacher_probs))**2).mean() > 1e-4


def test_colour_jitter_of_zero_strength_leaves_equal_networks_consistent() -> None:
    model = build(
        perturbations=[dict(type='ColourJitterPerturbation', brightness=0.0, contrast=0.0, saturation=0.0, hue=0.0)])
    # The frozen teacher normalises its BatchNorm stem with running statistics; equal networks means
    # the student does so too (in training it would use batch statistics).
    model.eval()
    model.teacher.load_state_dict(model.student.state_dict())
    losses = model(**model.data_preprocessor(make_batch(labeled=(False, False)), training=True), mode='loss')
    assert losses['loss_seg_consistency'].item() < 1e-12
    assert losses['loss_feature_consistency'].item() < 1e-12


def test_colour_jitter_must_use_the_preprocessor_normalisation() -> None:
    with pytest.raises(ValueError, match='ColourJitterPerturbation.mean'):
        build(perturbations=[dict(type='ColourJitterPerturbation', mean=(0.0, 0.0, 0.0))])


def test_mean_teacher_hook_applies_the_ema_formula(model) -> None:
    teacher_before = {key: value.clone() for key, value in model.teacher.state_dict().items()}
    student = model.student.state_dict()
    MeanTeacherHook(momentum=0.001, skip_buffer=False).momentum_update(model, 0.001)
    for key, value in model.teacher.state_dict().items():
        if value.dtype.is_floating_point:
            torch.testing.assert_close(value, 0.999 * teacher_before[key] + 0.001 * student[key])


def test_predict_and_tensor_modes_follow_semi_test_cfg(model) -> None:
    model.eval()
    data = model.data_preprocessor(make_batch(labeled=(True, False)), training=False)
    with torch.no_grad():
        teacher_logits = model(**data, mode='tensor')
        samples = model(**copy.deepcopy(data), mode='predict')
        model.semi_test_cfg['predict_on'] = 'student'
        student_logits = model(**data, mode='tensor')
        model.semi_test_cfg['predict_on'] = 'teacher'
    torch.testing.assert_close(teacher_logits, model.teacher(**data, mode='tensor'))
    torch.testing.assert_close(student_logits, model.student(**data, mode='tensor'))
    assert not torch.allclose(teacher_logits, student_logits)
    torch.testing.assert_close(samples[0].pred_bev_seg.probs, teacher_logits[0].sigmoid())
    with pytest.raises(ValueError, match='predict_on'):
        build(semi_test_cfg=dict(predict_on='ema'))


def test_supervised_checkpoint_warm_starts_teacher_and_student(tmp_path) -> None:
    register_all_modules(init_default_scope=True)
    torch.manual_seed(1)
    supervised = MODELS.build(tiny_segmentor_cfg())
    torch.save(dict(meta=dict(), state_dict=supervised.state_dict()), tmp_path / 'sup.pth')
    model = build()
    load_checkpoint(model, str(tmp_path / 'sup.pth'), strict=True)
    for branch in (model.teacher, model.student):
        for key, value in supervised.state_dict().items():
            torch.testing.assert_close(branch.state_dict()[key], value)
    # A semi checkpoint (prefixed keys) loads as it is.
    torch.save(dict(state_dict=model.state_dict()), tmp_path / 'semi.pth')
    reloaded = build()
    load_checkpoint(reloaded, str(tmp_path / 'semi.pth'), strict=True)
    for key, value in model.state_dict().items():
        torch.testing.assert_close(reloaded.state_dict()[key], value)


# ------------------------------------------------------------------------------------- real Runner
SYNTHETIC_CONFIG = 'configs/semibevseg/semibevseg_pon_r18-fpn_1xb2-2k_semi-0.1-synthetic-nus-bevseg.py'


class EMARecorder(Hook):
    """Checks, after the EMA hook, that teacher = a_t teacher_before + (1 - a_t) student_after (the ramp)."""

    priority = 'LOWEST'

    def __init__(self, max_decay: float) -> None:
        self.max_decay = max_decay
        self.deviations, self.log_keys, self.unlabeled_K = [], [], []

    def before_train_iter(self, runner, batch_idx: int, data_batch: dict = None) -> None:
        self.before = {
            key: value.clone()
            for key, value in runner.model.teacher.state_dict().items() if value.dtype.is_floating_point
        }
        self.unlabeled_K += [
            sample.metainfo['cam2img'] for sample in data_batch['data_samples'] if not sample.metainfo['is_labeled']
        ]

    def after_train_iter(self, runner, batch_idx: int, data_batch: dict = None, outputs: dict = None) -> None:
        teacher, student = runner.model.teacher.state_dict(), runner.model.student.state_dict()
        decay = min(1 - 1 / (runner.iter + 2), self.max_decay)  # update t = runner.iter + 1
        self.deviations.append(
            max((teacher[key] - (decay * before + (1 - decay) * student[key])).abs().max().item()
                for key, before in self.before.items()))
        self.log_keys.append(set(outputs))


def test_semi_config_trains_with_the_runner_and_evaluates_teacher_and_student(converted_synthetic, tmp_path) -> None:
    import json

    from mmengine.runner import Runner

    from projects.SemiBEVSeg.semibevseg.engine import load_config

    ratio = '0.05'
    assert converted_synthetic['label_ratio'] == float(ratio)
    cfg = load_config(SYNTHETIC_CONFIG)
    root = converted_synthetic['data_root']
    labeled, unlabeled = cfg.train_dataloader.dataset.datasets
    for dataset, subset in ((labeled, 'labeled'), (unlabeled, 'unlabeled')):
        dataset.data_root = root
        dataset.ann_file = f'semibevseg_infos_train_{subset}-{ratio}.json'
    cfg.val_dataloader.dataset.data_root = root
    cfg.val_dataloader.dataset.indices = 4
    cfg.test_dataloader = cfg.val_dataloader
    for loader in (cfg.train_dataloader, cfg.val_dataloader):
        loader.num_workers, loader.persistent_workers = 0, False
    cfg.train_cfg.max_iters = cfg.train_cfg.val_interval = cfg.default_hooks.checkpoint.interval = 3
    cfg.default_hooks.logger.interval = 1
    cfg.visualizer.vis_backends = [dict(type='LocalVisBackend')]
    cfg.work_dir = str(tmp_path)
    runner = Runner.from_cfg(cfg)
    (ema_hook, ) = [hook for hook in cfg.custom_hooks if hook.type == 'EMAWarmupMeanTeacherHook']
    recorder = EMARecorder(ema_hook.max_decay)
    runner.register_hook(recorder)
    runner.train()

    assert len(recorder.deviations) == 3 and max(recorder.deviations) < 1e-6
    for keys in recorder.log_keys:
        assert {'sup_loss_dice', 'loss_seg_consistency', 'loss_feature_consistency'} <= keys
    assert len(recorder.unlabeled_K) == 3 * cfg.train_dataloader.batch_size // 2  # half of every batch
    with open(next((tmp_path / runner.timestamp / 'vis_data').glob('*.json'))) as stream:
        records = [json.loads(line) for line in stream]
    validation = next(record for record in records if 'teacher/mIoU' in record)
    assert 'student/mIoU' in validation and 'teacher/IoU_drivable_area' in validation
    assert (tmp_path / 'iter_3.pth').is_file()
    assert list(tmp_path.glob('best_teacher_mIoU_iter_3.pth'))
