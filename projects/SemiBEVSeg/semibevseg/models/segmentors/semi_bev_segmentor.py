"""Mean Teacher for BEV segmentation with segmentation and BEV-feature consistency (Semi-BEVseg)."""
from functools import partial
from typing import Dict, List, Optional, Sequence, Tuple

import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample
from torch import nn

from .bev_segmentor import BEVSegmentor
from .mixed_batch import split_batch, supervised_losses
from .perturbation_views import align_to_view, build_perturbations, perturb
from .two_network_segmentor import TwoNetworkSegmentor

SampleList = List[Det3DDataSample]


@MODELS.register_module()
class SemiBEVSegmentor(TwoNetworkSegmentor):
    """A student trained by gradient descent and a teacher that is its EMA, both ``BEVSegmentor`` s.

    One training step on a batch mixing labeled and unlabeled samples (metainfo ``is_labeled``):

    - the student on the labeled images -> ``sup_`` losses (the student head's Dice / BCE);
    - the teacher, under ``torch.no_grad``, on the unlabeled images with *their own* K;
    - the student on the perturbed unlabeled images (``perturbations``, by default the horizontal flip
      with the flipped K, a copy);
    - ``loss_seg_consistency = MSE(sigmoid(student logits), sigmoid(teacher logits) in the student's
      frame)`` and ``loss_feature_consistency`` the same on the 64 x 98 x 100 BEV features; the teacher's
      outputs are constants.

    The student runs once over labeled and perturbed unlabeled images together. The teacher is updated
    outside the model by ``mmdet.MeanTeacherHook`` and both are evaluated by ``mmdet.TeacherStudentValLoop``
    (attributes ``teacher``, ``student``, ``semi_train_cfg``, ``semi_test_cfg``). A supervised
    ``BEVSegmentor`` checkpoint (keys without a ``teacher.`` / ``student.`` prefix) loads into both
    (:class:`TwoNetworkSegmentor`'s warm start).

    Args:
        segmentor: ``BEVSegmentor`` config, built twice.
        seg_consistency_loss: Loss on probabilities (``mmdet.MSELoss``, ``loss_weight`` = lambda1 = 2e-3);
            ``None`` or a zero weight switches it off.
        feature_consistency_loss: Loss on BEV features (lambda2 = 2e-4); ``None`` / zero weight: off.
        perturbations: Student-view perturbations applied in order (``HorizontalFlipPerturbation``,
            ``ColourJitterPerturbation`` or both).
        bev_augmentation: Optional ``BEVSpaceAugmentation`` of the student's BEV feature together with its
            targets (labels, or the teacher's outputs), for the augmentation comparison.
        semi_train_cfg: ``sup_weight`` (1.0) scales the supervised losses; ``freeze_teacher`` (True) keeps
            the teacher without gradients and in eval mode.
        semi_test_cfg: ``predict_on``: ``'teacher'`` (default) or ``'student'``.
        data_preprocessor: ``mmdet3d.Det3DDataPreprocessor`` config (the segmentor's own is unused).
        init_cfg: mmengine initialisation config.
    """

    network_names = ('teacher', 'student')

    def __init__(self,
                 segmentor: dict,
                 seg_consistency_loss: Optional[dict] = dict(type='mmdet.MSELoss', loss_weight=2e-3),
                 feature_consistency_loss: Optional[dict] = dict(type='mmdet.MSELoss', loss_weight=2e-4),
                 perturbations: Sequence[dict] = (dict(type='HorizontalFlipPerturbation'), ),
                 bev_augmentation: Optional[dict] = None,
                 semi_train_cfg: Optional[dict] = None,
                 semi_test_cfg: Optional[dict] = None,
                 data_preprocessor: Optional[dict] = None,
                 init_cfg: Optional[dict] = None) -> None:
        super().__init__(
            semi_train_cfg={
                **dict(freeze_teacher=True),
                **(semi_train_cfg or {})
            },
            semi_test_cfg=semi_test_cfg,
            data_preprocessor=data_preprocessor,
            init_cfg=init_cfg)
        self.student: BEVSegmentor = MODELS.build(segmentor)
        self.teacher: BEVSegmentor = MODELS.build(segmentor)
        self.seg_consistency_loss = self._build_optional_loss(seg_consistency_loss)
        self.feature_consistency_loss = self._build_optional_loss(feature_consistency_loss)
        self.perturbations = build_perturbations(perturbations, 'SemiBEVSegmentor')
        for perturbation in self.perturbations:
            self._check_normalisation(perturbation)
        self.bev_augmentation = None if bev_augmentation is None else MODELS.build(bev_augmentation)
        if self.semi_train_cfg['freeze_teacher']:
            self.teacher.requires_grad_(False)
            self.teacher.eval()

    def _check_normalisation(self, perturbation: nn.Module) -> None:
        """A perturbation that un-normalises pixels must use the data preprocessor's mean and std."""
        expected = [getattr(self.data_preprocessor, name, None) for name in ('mean', 'std')]
        given = [getattr(perturbation, name, None) for name in ('mean', 'std')]
        if None in expected or None in given:
            return
        for name, mine, theirs in zip(('mean', 'std'), given, expected):
            if not torch.allclose(mine.flatten().float(), theirs.flatten().float()):
                raise ValueError(f'{type(perturbation).__name__}.{name} {mine.flatten().tolist()} differs from the '
                                 f'data preprocessor {name} {theirs.flatten().tolist()}')

    @staticmethod
    def _build_optional_loss(cfg: Optional[dict]) -> Optional[nn.Module]:
        if cfg is None or cfg.get('loss_weight', 1.0) == 0:
            return None
        return MODELS.build(cfg)

    def train(self, mode: bool = True) -> 'SemiBEVSegmentor':
        """Train the student; a frozen teacher stays in eval mode (its targets are deterministic)."""
        super().train(mode)
        if self.semi_train_cfg['freeze_teacher']:
            self.teacher.eval()
        return self

    @property
    def uses_consistency(self) -> bool:
        """Whether unlabeled samples contribute to the loss."""
        return self.seg_consistency_loss is not None or self.feature_consistency_loss is not None

    # ----------------------------------------------------------------------------------------- training
    @torch.no_grad()
    def teacher_targets(self, imgs: torch.Tensor, cam2img: torch.Tensor,
                        img_shape: Tuple[int, int]) -> Dict[str, torch.Tensor]:
        """Teacher outputs on its own view, mapped into the student's view (constants, no graph).

        Args:
            imgs: ``B x 3 x H x W`` unlabeled images.
            cam2img: ``B x 3 x 3`` their own intrinsics.
            img_shape: ``(H, W)``.

        Returns:
            ``bev_feature`` (``B x 64 x 98 x 100``) and, when the segmentation consistency is on,
            ``probs`` (``B x 14 x 196 x 200``).
        """
        bev_feature = self.teacher.extract_bev_feature(imgs, cam2img, img_shape)
        targets = dict(bev_feature=bev_feature)
        if self.seg_consistency_loss is not None:
            targets['probs'] = self.teacher.decode_bev(bev_feature).sigmoid()
        return {key: align_to_view(self.perturbations, value) for key, value in targets.items()}

    def loss(self, inputs: Dict[str, torch.Tensor], data_samples: SampleList) -> Dict[str, torch.Tensor]:
        """Loss dict of a mixed batch: ``sup_*``, ``loss_seg_consistency``, ``loss_feature_consistency``."""
        imgs = inputs['imgs']
        labeled, unlabeled = split_batch(data_samples)
        if not self.uses_consistency:
            unlabeled = []
        if not labeled and not unlabeled:
            raise ValueError('SemiBEVSegmentor got a batch with nothing to learn from: no labeled samples and '
                             'no unlabeled ones with a consistency loss switched on')
        cam2img, img_shape = BEVSegmentor.camera_inputs(data_samples, imgs.device)
        student_imgs, student_cam2img = [imgs[labeled]], [cam2img[labeled]]
        if unlabeled:
            targets = self.teacher_targets(imgs[unlabeled], cam2img[unlabeled], img_shape)
            # New tensors: the teacher's inputs stay as they are.
            view_imgs, view_cam2img = perturb(self.perturbations, imgs[unlabeled], cam2img[unlabeled], img_shape)
            student_imgs.append(view_imgs)
            student_cam2img.append(view_cam2img)
        bev_feature = self.student.extract_bev_feature(torch.cat(student_imgs), torch.cat(student_cam2img),
                                                       img_shape)  # (L + U) x 64 x 98 x 100
        num_labeled = len(labeled)
        decoded = bev_feature if self.seg_consistency_loss is not None else bev_feature[:num_labeled]
        matrices = None
        if self.bev_augmentation is not None:
            matrices = self.bev_augmentation.sample(decoded.shape[0], decoded.device)
            decoded, _ = self.bev_augmentation.warp(decoded, matrices)
        logits = self.student.decode_bev(decoded)

        losses = {}
        if labeled:
            warp_labels = None if matrices is None else \
                partial(self.bev_augmentation.warp_labels, matrices=matrices[:num_labeled])
            losses.update(
                supervised_losses(
                    self.student.head,
                    logits[:num_labeled], [data_samples[i] for i in labeled],
                    self.semi_train_cfg['sup_weight'],
                    warp_labels=warp_labels))
        if unlabeled:
            losses.update(
                self._consistency_losses(bev_feature[num_labeled:], logits[num_labeled:], targets,
                                         None if matrices is None else matrices[num_labeled:]))
        return losses

    def _consistency_losses(self, student_feature: torch.Tensor, student_logits: torch.Tensor,
                            targets: Dict[str,
                                          torch.Tensor], matrices: Optional[torch.Tensor]) -> Dict[str, torch.Tensor]:
        losses = {}
        if self.feature_consistency_loss is not None:
            # Under autocast the BEV features are bfloat16 / float16; the squared errors and their mean are
            # taken in float32 (the loss weights are 1e-4-scale, and so are the differences late in training).
            losses['loss_feature_consistency'] = self.feature_consistency_loss(student_feature.float(),
                                                                               targets['bev_feature'].float())
        if self.seg_consistency_loss is not None:
            student_probs = student_logits.sigmoid()
            if matrices is None:
                losses['loss_seg_consistency'] = self.seg_consistency_loss(student_probs, targets['probs'])
            else:
                target, inside = self.bev_augmentation.warp(targets['probs'], matrices)
                weight = inside.to(student_probs.dtype)
                losses['loss_seg_consistency'] = self.seg_consistency_loss(
                    student_probs, target, weight=weight, avg_factor=weight.sum().clamp(min=1) * student_probs.shape[1])
        return losses
