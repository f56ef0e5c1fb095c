"""1x1 multi-label classifier over the BEV decoder output, trained with soft Dice (or a weighted BCE)."""
import math
from typing import Dict, Optional, Sequence, Tuple, Union

import torch
from mmdet3d.registry import MODELS
from mmengine.model import BaseModule
from torch import nn

from ...structures import BEV_CLASS_PRIORS, NUM_BEV_CLASSES


@MODELS.register_module()
class DiceBEVHead(BaseModule):
    """Per-class sigmoid logits on the label grid (multi-label: a cell may hold several classes).

    Args:
        in_channels: Channels of the decoder output.
        num_classes: Number of BEV classes (14).
        class_priors: Initialise the classifier as PON does (zero weights, bias ``logit(prior)``) with a
            single prior, one per class, or ``'nuscenes'`` for :data:`BEV_CLASS_PRIORS`; ``None`` keeps the
            default initialisation.
        loss: Loss config (``BEVDiceLoss``, ``PONOccupancyLoss``, ``ClassWeightedBCELoss``), or a list of them
            whose terms are summed (e.g. Dice + BCE: Dice alone drives classes the network cannot yet localise
            to p -> 1 everywhere, where the sigmoid saturates; the BCE term keeps the probabilities calibrated).
        init_cfg: mmengine initialisation config.
    """

    def __init__(self,
                 in_channels: int = 256,
                 num_classes: int = NUM_BEV_CLASSES,
                 class_priors: Optional[Union[str, float, Sequence[float]]] = None,
                 loss: Union[dict, Sequence[dict]] = dict(type='BEVDiceLoss', use_valid_mask=True),
                 init_cfg: Optional[dict] = None) -> None:
        super().__init__(init_cfg=init_cfg)
        self.num_classes = num_classes
        self.classifier = nn.Conv2d(in_channels, num_classes, 1)
        self.class_priors = self._resolve_priors(class_priors, num_classes)
        self.loss_modules = nn.ModuleList([MODELS.build(cfg) for cfg in ([loss] if isinstance(loss, dict) else loss)])
        names = [module.loss_name for module in self.loss_modules]
        if not names or len(set(names)) != len(names):
            raise ValueError(f'DiceBEVHead.loss: give one or more losses with distinct loss_name, got {names}')

    @staticmethod
    def _resolve_priors(class_priors: Optional[Union[str, float, Sequence[float]]],
                        num_classes: int) -> Optional[Tuple[float, ...]]:
        if class_priors is None:
            return None
        if isinstance(class_priors, str):
            if class_priors != 'nuscenes':
                raise ValueError(f"DiceBEVHead.class_priors: unknown name {class_priors!r}, expected 'nuscenes'")
            class_priors = BEV_CLASS_PRIORS
        if isinstance(class_priors, (int, float)):
            class_priors = [float(class_priors)] * num_classes
        priors = tuple(float(p) for p in class_priors)
        if len(priors) != num_classes or not all(0 < p < 1 for p in priors):
            raise ValueError(f'DiceBEVHead.class_priors must be {num_classes} probabilities in (0, 1), got {priors}')
        return priors

    def init_weights(self) -> None:
        """Default init, then PON's prior init of the classifier when ``class_priors`` is set."""
        super().init_weights()
        if self.class_priors is not None:
            with torch.no_grad():
                self.classifier.weight.zero_()
                self.classifier.bias.copy_(torch.tensor([math.log(p / (1 - p)) for p in self.class_priors]))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        """``B x C x Z x X`` decoder output -> ``B x num_classes x Z x X`` logits."""
        return self.classifier(features)

    def loss(self, logits: torch.Tensor, labels: torch.Tensor, valid: torch.Tensor) -> Dict[str, torch.Tensor]:
        """Loss dict of a labeled batch.

        Args:
            logits: ``B x num_classes x Z x X``.
            labels: ``B x num_classes x Z x X`` bool ground truth.
            valid: ``B x 1 x Z x X`` bool validity.
        """
        if logits.shape != labels.shape:
            raise ValueError(f'DiceBEVHead: logits {tuple(logits.shape)} and gt_bev_seg.label '
                             f'{tuple(labels.shape)} differ (is the label grid the model grid?)')
        return {module.loss_name: module(logits, labels, valid) for module in self.loss_modules}

    @staticmethod
    def predict(logits: torch.Tensor, threshold: float = 0.5) -> Tuple[torch.Tensor, torch.Tensor]:
        """Per-class probabilities and the thresholded multi-label map (``p > threshold``).

        Args:
            logits: ``B x C x Z x X``.
            threshold: Probability above which a class is predicted.

        Returns:
            ``(probs float, labels bool)``, each ``B x C x Z x X``.
        """
        probs = logits.sigmoid()
        return probs, probs > threshold
