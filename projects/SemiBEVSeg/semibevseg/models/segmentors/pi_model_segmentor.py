"""Pi-Model for BEV segmentation: one network, flip consistency with gradients through both views."""
from typing import Any, Dict, List, Optional, Sequence

import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample

from .bev_segmentor import BEVSegmentor
from .mixed_batch import split_batch, supervised_losses
from .perturbation_views import align_to_view, build_perturbations, with_perturbed_views

SampleList = List[Det3DDataSample]


@MODELS.register_module()
class PiModelSegmentor(BEVSegmentor):
    """A ``BEVSegmentor`` trained with the Pi-Model (Laine & Aila, 2017) on unlabeled images.

    One training step on a batch mixing labeled and unlabeled samples (metainfo ``is_labeled``): the one
    network sees the labeled images, the unlabeled images ``x`` with their own K, and their perturbed
    views (by default ``flip(x)`` with the flipped K, a copy) in a single pass, all with gradients.
    ``loss_seg_consistency = MSE(sigmoid(f(view)), sigmoid(f(x)) in the view's frame)``: unlike Mean
    Teacher, neither side is detached, so the consistency pulls both predictions towards each other. The
    supervised loss (``sup_`` + the head's Dice / BCE) is the labeled part's. Being a ``BEVSegmentor``,
    it predicts, evaluates (``ValLoop``) and loads supervised checkpoints as one.

    Args:
        consistency_loss: Loss on probabilities (``mmdet.MSELoss``, the paper's weight 5e-3).
        perturbations: Perturbations that make the second view, applied in order.
        semi_train_cfg: ``sup_weight`` (1.0) scales the supervised losses.
        segmentor_args: ``backbone``, ``neck``, ``view_transformer``, ``decoder``, ``head``,
            ``data_preprocessor``, ``test_cfg``, ``channels_last``, ``init_cfg``: as :class:`BEVSegmentor`.
    """

    def __init__(self,
                 consistency_loss: dict = dict(type='mmdet.MSELoss', loss_weight=5e-3),
                 perturbations: Sequence[dict] = (dict(type='HorizontalFlipPerturbation'), ),
                 semi_train_cfg: Optional[dict] = None,
                 **segmentor_args: Any) -> None:
        super().__init__(**segmentor_args)
        self.semi_train_cfg = {**dict(sup_weight=1.0), **(semi_train_cfg or {})}
        self.consistency_loss = MODELS.build(consistency_loss)
        self.perturbations = build_perturbations(perturbations, 'PiModelSegmentor')

    def loss(self, inputs: Dict[str, torch.Tensor], data_samples: SampleList) -> Dict[str, torch.Tensor]:
        """Loss dict of a mixed batch: ``sup_<head loss>`` and ``loss_seg_consistency``."""
        imgs = inputs['imgs']
        labeled, unlabeled = split_batch(data_samples)
        cam2img, img_shape = self.camera_inputs(data_samples, imgs.device)
        # L + 2U images: labeled, unlabeled in their own view, unlabeled perturbed.
        batch_imgs, batch_cam2img = with_perturbed_views(self.perturbations, imgs, cam2img, img_shape, labeled,
                                                         unlabeled, 1)
        logits = self.forward_bev(batch_imgs, batch_cam2img, img_shape)['logits']
        num_labeled, num_unlabeled = len(labeled), len(unlabeled)

        losses = {}
        if labeled:
            losses.update(
                supervised_losses(self.head, logits[:num_labeled], [data_samples[i] for i in labeled],
                                  self.semi_train_cfg['sup_weight']))
        if unlabeled:
            plain_probs = logits[num_labeled:num_labeled + num_unlabeled].sigmoid()
            view_probs = logits[num_labeled + num_unlabeled:].sigmoid()
            losses['loss_seg_consistency'] = self.consistency_loss(view_probs,
                                                                   align_to_view(self.perturbations, plain_probs))
        return losses
