"""BEVSegmentor: built from config, its loss / predict / tensor modes and the exposed BEV feature."""
import numpy as np
import pytest
import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample
from mmdet3d.utils import register_all_modules
from mmengine.structures import PixelData
from test_semi_bev_segmentor import semi_cfg, tiny_segmentor_cfg

import projects.SemiBEVSeg.semibevseg  # noqa: F401  (registers the components)

HEIGHT, WIDTH = 128, 256
K = [[200.0, 0.0, 131.0], [0.0, 190.0, 60.0], [0.0, 0.0, 1.0]]


def tiny_model_cfg() -> dict:
    """The PON architecture at toy width (ResNet-18, 32-channel FPN, 16-channel BEV feature) with its preprocessor."""
    return dict(tiny_segmentor_cfg(), data_preprocessor=semi_cfg()['data_preprocessor'])


def make_batch(batch_size: int = 2, labeled: bool = True, seed: int = 0) -> dict:
    generator = torch.Generator().manual_seed(seed)
    samples = []
    for index in range(batch_size):
        sample = Det3DDataSample(
            metainfo=dict(
                cam2img=np.array(K) * [[1 + 0.1 * index], [1], [1]],
                img_shape=(HEIGHT, WIDTH),
                ori_shape=(HEIGHT, WIDTH),
                img_path=f'img_{index}.jpg'))
        if labeled:
            sample.gt_bev_seg = PixelData(
                label=torch.rand(14, 196, 200, generator=generator) > 0.7,
                valid=torch.rand(1, 196, 200, generator=generator) > 0.2)
        samples.append(sample)
    imgs = [
        torch.randint(0, 256, (3, HEIGHT, WIDTH), dtype=torch.uint8, generator=generator) for _ in range(batch_size)
    ]
    return dict(inputs=dict(img=imgs), data_samples=samples)


@pytest.fixture(scope='module')
def model():
    register_all_modules(init_default_scope=True)
    torch.manual_seed(0)
    model = MODELS.build(tiny_model_cfg())
    model.init_weights()
    return model


def test_loss_mode_gives_a_differentiable_dice_loss(model) -> None:
    model.train()
    data = model.data_preprocessor(make_batch(), training=True)
    losses = model(**data, mode='loss')
    assert set(losses) == {'loss_dice'} and losses['loss_dice'].ndim == 0
    model.zero_grad()
    losses['loss_dice'].backward()
    assert model.backbone.conv1.weight.grad.abs().sum() > 0
    assert model.view_transformer.levels[0].dense.weight.grad.abs().sum() > 0


def test_predict_mode_sets_probabilities_and_thresholded_labels(model) -> None:
    model.eval()
    data = model.data_preprocessor(make_batch(labeled=False), training=False)
    with torch.no_grad():
        samples = model(**data, mode='predict')
    for sample in samples:
        pred = sample.pred_bev_seg
        assert pred.probs.shape == (14, 196, 200) and pred.probs.dtype == torch.float32
        assert pred.label.dtype == torch.bool
        assert torch.equal(pred.label, pred.probs > model.test_cfg['threshold'])


def test_tensor_mode_and_the_exposed_bev_feature(model) -> None:
    model.eval()
    data = model.data_preprocessor(make_batch(), training=False)
    with torch.no_grad():
        logits = model(**data, mode='tensor')
        cam2img, img_shape = model.camera_inputs(data['data_samples'])
        outputs = model.forward_bev(data['inputs']['imgs'], cam2img, img_shape)
    assert logits.shape == (2, 14, 196, 200)
    assert outputs['bev_feature'].shape == (2, 16, 98, 100)
    torch.testing.assert_close(outputs['logits'], logits)
    torch.testing.assert_close(model.decode_bev(outputs['bev_feature']), logits)
    assert img_shape == (HEIGHT, WIDTH)
    assert cam2img[1, 0, 0].item() == pytest.approx(220.0)  # each sample's own K


def test_missing_metainfo_and_mixed_shapes_are_rejected(model) -> None:
    data = model.data_preprocessor(make_batch(), training=False)
    data['data_samples'][1].set_metainfo(dict(img_shape=(HEIGHT, WIDTH - 8)))
    with pytest.raises(ValueError, match='one img_shape per batch'):
        model(**data, mode='tensor')
    bare = Det3DDataSample(metainfo=dict(img_shape=(HEIGHT, WIDTH), img_path='x.jpg'))
    with pytest.raises(ValueError, match="no metainfo 'cam2img'"):
        model.camera_inputs([bare])
    unlabeled = model.data_preprocessor(make_batch(labeled=False), training=True)
    with pytest.raises(ValueError, match='no gt_bev_seg'):
        model(**unlabeled, mode='loss')


def test_channels_last_keeps_the_layout_through_init_and_gives_the_same_outputs() -> None:
    register_all_modules(init_default_scope=True)
    torch.manual_seed(0)
    reference = MODELS.build(tiny_model_cfg())
    reference.init_weights()
    fast = MODELS.build(dict(tiny_model_cfg(), channels_last=True))
    fast.init_weights()
    fast.load_state_dict(reference.state_dict())
    convolutions = [p for p in fast.parameters() if p.dim() == 4 and p.shape[-1] > 1]
    assert convolutions and all(p.is_contiguous(memory_format=torch.channels_last) for p in convolutions)
    assert not all(
        p.is_contiguous(memory_format=torch.channels_last)
        for p in reference.parameters() if p.dim() == 4 and p.shape[-1] > 1)
    reference.eval()
    fast.eval()
    data = reference.data_preprocessor(make_batch(), training=False)
    with torch.no_grad():
        expected = reference(**data, mode='tensor')
        logits = fast(**data, mode='tensor')
    assert logits.shape == expected.shape
    torch.testing.assert_close(logits, expected, rtol=1e-4, atol=1e-4)


def test_logits_are_float32_under_bfloat16_autocast(model) -> None:
    model.eval()
    data = model.data_preprocessor(make_batch(), training=False)
    with torch.no_grad(), torch.autocast('cpu', dtype=torch.bfloat16):
        outputs = model.forward_bev(data['inputs']['imgs'], *model.camera_inputs(data['data_samples']))
    # Backbone, view transformer and decoder ran in bfloat16; losses and the metric read float32 logits.
    assert outputs['bev_feature'].dtype == torch.bfloat16
    assert outputs['logits'].dtype == torch.float32
