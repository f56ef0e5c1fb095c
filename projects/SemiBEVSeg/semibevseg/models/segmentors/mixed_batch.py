"""A training batch mixing labeled and unlabeled samples: split it, and the labeled part's supervised losses.

Shared by every semi-supervised segmentor (Mean Teacher, CPS, Pi-Model, UniMatch).
"""
from typing import Callable, Dict, List, Optional, Tuple

import torch
from mmdet3d.structures import Det3DDataSample
from torch import nn

from .bev_segmentor import BEVSegmentor

SampleList = List[Det3DDataSample]
LabelWarp = Callable[[torch.Tensor, torch.Tensor], Tuple[torch.Tensor, torch.Tensor]]


def split_batch(data_samples: SampleList) -> Tuple[List[int], List[int]]:
    """Indices of the labeled and the unlabeled samples (metainfo ``is_labeled``), each in batch order.

    Raises:
        ValueError: if a sample has no ``is_labeled`` metainfo.
    """
    labeled, unlabeled = [], []
    for index, sample in enumerate(data_samples):
        if 'is_labeled' not in sample.metainfo:
            raise ValueError(f'data sample {index} ({sample.metainfo.get("img_path", "?")}) has no metainfo '
                             "'is_labeled'; PackBEVSegInputs must pack it")
        (labeled if sample.metainfo['is_labeled'] else unlabeled).append(index)
    return labeled, unlabeled


def supervised_losses(head: nn.Module,
                      logits: torch.Tensor,
                      data_samples: SampleList,
                      sup_weight: float,
                      prefix: str = 'sup_',
                      warp_labels: Optional[LabelWarp] = None) -> Dict[str, torch.Tensor]:
    """The head's losses on labeled logits against the samples' ``gt_bev_seg``, renamed and weighted.

    Args:
        head: The network's ``DiceBEVHead`` (its ``loss`` gives ``loss_dice`` or ``loss_bce``).
        logits: ``L x C x Z x X`` logits of the labeled samples, in the order of ``data_samples``.
        data_samples: The ``L`` labeled samples.
        sup_weight: ``semi_train_cfg.sup_weight``, the factor on every supervised term.
        prefix: Put before each head loss name (``'sup_'``; CPS names its networks' ``'sup_1_'``, ``'sup_2_'``).
        warp_labels: Maps labels ``L x C x Z x X`` and validity ``L x 1 x Z x X`` into the logits' frame
            when the BEV feature was augmented (``BEVSpaceAugmentation.warp_labels``).

    Returns:
        ``{prefix + head loss name: sup_weight x loss}``.
    """
    labels, valid = BEVSegmentor.ground_truth(data_samples)
    labels, valid = labels.to(logits.device), valid.to(logits.device)
    if warp_labels is not None:
        labels, valid = warp_labels(labels, valid)
    return {f'{prefix}{name}': value * sup_weight for name, value in head.loss(logits, labels, valid).items()}
