"""UniMatch for BEV segmentation: weak-to-strong pseudo-labels, two strong image views, a feature stream."""
from typing import Any, Dict, List, Optional, Sequence

import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample
from torch import nn

from .bev_segmentor import BEVSegmentor
from .mixed_batch import split_batch, supervised_losses
from .perturbation_views import align_to_view, build_perturbations, with_perturbed_views

SampleList = List[Det3DDataSample]

# UniMatch's strong augmentation without CutMix (a pasted patch of another image has no BEV target):
# colour jitter (0.5, 0.5, 0.5, 0.25), grayscale p 0.2, blur sigma U(0.1, 2) p 0.5, and Cutout-like erasing.
UNIMATCH_STRONG_PERTURBATIONS = (
    dict(type='ColourJitterPerturbation', brightness=0.5, contrast=0.5, saturation=0.5, hue=0.25),
    dict(type='RandomGrayscalePerturbation', prob=0.2),
    dict(type='GaussianBlurPerturbation', prob=0.5, sigma_range=(0.1, 2.0)),
    dict(type='RandomErasingPerturbation', prob=0.5, area_range=(0.02, 0.4)),
)


@MODELS.register_module()
class UniMatchSegmentor(BEVSegmentor):
    """A ``BEVSegmentor`` trained with UniMatch (Yang et al., CVPR 2023) on unlabeled images.

    The teacher is the network itself on the weak view, as in UniMatch (no EMA): its per-class
    probabilities ``q = sigmoid(f(x_w))`` on the unlabeled images (as loaded, their own K), detached,
    give hard multi-label pseudo-labels ``q > 0.5``, kept where ``max(q, 1 - q) >= tau``
    (``pseudo_label_loss``, a :class:`BEVPseudoLabelLoss`). They supervise three streams:

    - two strong views ``x_s1``, ``x_s2``: independent draws of ``strong_perturbations`` (photometric
      by default, so K and the BEV frame stay; a geometric perturbation maps the pseudo-labels with its
      ``align_to_student``);
    - the feature-perturbation stream: ``Dropout2d(feature_dropout)`` on the weak view's 64 x 98 x 100
      BEV feature, decoded again (UniMatch drops encoder features before its decoder; the BEV feature is
      what this model's decoder reads).

    Losses: ``sup_<head loss>`` on the labeled images and ``stream_weights`` (UniMatch's 0.25 / 0.25 /
    0.5) times the pseudo-label loss, whose ``loss_weight`` is the method's consistency weight (1e-3), as
    ``loss_strong_view_1``, ``loss_strong_view_2``, ``loss_feature_perturbation``; ``confident_ratio``
    (the kept fraction of entries) is logged, not optimised. One pass of the image network runs over the
    labeled, weak and both strong images (``L + 3U``); the decoder also runs over the dropped-out weak
    features. Evaluates (``ValLoop``) and loads checkpoints as a ``BEVSegmentor``.

    Args:
        pseudo_label_loss: :class:`BEVPseudoLabelLoss` config (threshold, ``confidence_threshold`` tau,
            criterion, ``loss_weight``).
        strong_perturbations: Perturbation chain drawn twice per step for the two strong views.
        feature_dropout: Channel dropout probability of the feature-perturbation stream.
        stream_weights: Weights of strong view 1, strong view 2 and the feature stream.
        semi_train_cfg: ``sup_weight`` (1.0) scales the supervised losses.
        segmentor_args: ``backbone``, ``neck``, ``view_transformer``, ``decoder``, ``head``,
            ``data_preprocessor``, ``test_cfg``, ``channels_last``, ``init_cfg``: as :class:`BEVSegmentor`.
    """

    def __init__(self,
                 pseudo_label_loss: dict = dict(
                     type='BEVPseudoLabelLoss',
                     threshold=0.5,
                     confidence_threshold=0.95,
                     criterion='bce',
                     loss_weight=1e-3),
                 strong_perturbations: Sequence[dict] = UNIMATCH_STRONG_PERTURBATIONS,
                 feature_dropout: float = 0.5,
                 stream_weights: Sequence[float] = (0.25, 0.25, 0.5),
                 semi_train_cfg: Optional[dict] = None,
                 **segmentor_args: Any) -> None:
        super().__init__(**segmentor_args)
        self.semi_train_cfg = {**dict(sup_weight=1.0), **(semi_train_cfg or {})}
        if not 0.0 <= feature_dropout < 1.0:
            raise ValueError(f'UniMatchSegmentor.feature_dropout must lie in [0, 1), got {feature_dropout}')
        if len(stream_weights) != 3 or any(weight < 0 for weight in stream_weights):
            raise ValueError('UniMatchSegmentor.stream_weights must be 3 non-negative weights (strong view 1, '
                             f'strong view 2, feature perturbation), got {stream_weights}')
        self.pseudo_label_loss = MODELS.build(pseudo_label_loss)
        self.strong_perturbations = build_perturbations(strong_perturbations, 'UniMatchSegmentor.strong')
        self.feature_perturbation = nn.Dropout2d(feature_dropout)
        self.stream_weights = tuple(float(weight) for weight in stream_weights)

    def loss(self, inputs: Dict[str, torch.Tensor], data_samples: SampleList) -> Dict[str, torch.Tensor]:
        """Loss dict of a mixed batch (see the class docstring for the keys)."""
        imgs = inputs['imgs']
        labeled, unlabeled = split_batch(data_samples)
        cam2img, img_shape = self.camera_inputs(data_samples, imgs.device)
        # L + 3U BEV features: labeled, weak, strong 1, strong 2; then the weak ones dropped out.
        batch_imgs, batch_cam2img = with_perturbed_views(self.strong_perturbations, imgs, cam2img, img_shape, labeled,
                                                         unlabeled, 2)
        bev_feature = self.extract_bev_feature(batch_imgs, batch_cam2img, img_shape)
        num_labeled, num_unlabeled = len(labeled), len(unlabeled)
        weak_feature = bev_feature[num_labeled:num_labeled + num_unlabeled]
        logits = self.decode_bev(torch.cat([bev_feature, self.feature_perturbation(weak_feature)]))

        losses = {}
        if labeled:
            losses.update(
                supervised_losses(self.head, logits[:num_labeled], [data_samples[i] for i in labeled],
                                  self.semi_train_cfg['sup_weight']))
        if unlabeled:
            streams = logits[num_labeled:].split(num_unlabeled)  # weak, strong 1, strong 2, feature-perturbed
            weak_probs = streams[0].detach().sigmoid()
            strong_targets = align_to_view(self.strong_perturbations, weak_probs)
            names = ('loss_strong_view_1', 'loss_strong_view_2', 'loss_feature_perturbation')
            targets = (strong_targets, strong_targets, weak_probs)
            for name, stream, target, weight in zip(names, streams[1:], targets, self.stream_weights):
                losses[name] = weight * self.pseudo_label_loss(stream, target)
            losses['confident_ratio'] = self.pseudo_label_loss.pseudo_labels(weak_probs)[1].float().mean()
        return losses
