"""Base of the semi-supervised segmentors that train two ``BEVSegmentor`` s of one config (Mean Teacher, CPS)."""
from abc import abstractmethod
from typing import ClassVar, Dict, List, Optional, Tuple, Union

import torch
from mmdet3d.structures import Det3DDataSample
from mmengine.model import BaseModel

from ...engine import NonFiniteLossGuardMixin
from .bev_segmentor import BEVSegmentor

SampleList = List[Det3DDataSample]


class TwoNetworkSegmentor(NonFiniteLossGuardMixin, BaseModel):
    """Two ``BEVSegmentor`` attributes named by ``network_names``; one of them predicts.

    Not registered: subclasses build the two networks (as attributes of those names) and define ``loss``.
    This base gives them

    - ``semi_train_cfg`` (``sup_weight`` 1.0 by default) and ``semi_test_cfg.predict_on``, which names the
      network that runs ``'predict'`` and ``'tensor'`` (default: the first name), checked at construction;
    - the mmengine ``forward`` dispatch;
    - checkpoint loading: a checkpoint of this model (keys prefixed with the network names) loads as it is;
      a single-``BEVSegmentor`` checkpoint (no such prefix) goes to :meth:`_load_single_network`, which
      copies it into both networks (a warm start) unless a subclass refuses it.

    Args:
        semi_train_cfg: Training options; ``sup_weight`` (1.0) scales the supervised losses.
        semi_test_cfg: ``predict_on``: one of ``network_names``.
        data_preprocessor: ``mmdet3d.Det3DDataPreprocessor`` config (the networks' own are unused).
        init_cfg: mmengine initialisation config.
    """

    network_names: ClassVar[Tuple[str, str]]

    def __init__(self,
                 semi_train_cfg: Optional[dict] = None,
                 semi_test_cfg: Optional[dict] = None,
                 data_preprocessor: Optional[dict] = None,
                 init_cfg: Optional[dict] = None) -> None:
        super().__init__(data_preprocessor=data_preprocessor, init_cfg=init_cfg)
        self.semi_train_cfg = {**dict(sup_weight=1.0), **(semi_train_cfg or {})}
        self.semi_test_cfg = {**dict(predict_on=self.network_names[0]), **(semi_test_cfg or {})}
        if self.semi_test_cfg['predict_on'] not in self.network_names:
            raise ValueError(f'{type(self).__name__}: semi_test_cfg.predict_on must be {self._expected_names}, '
                             f"got {self.semi_test_cfg['predict_on']!r}")

    @property
    def _expected_names(self) -> str:
        first, second = self.network_names
        return f'{first!r} or {second!r}'

    def network(self, name: str) -> BEVSegmentor:
        """The network called ``name`` (one of ``network_names``)."""
        if name not in self.network_names:
            raise ValueError(f'{type(self).__name__}: network must be {self._expected_names}, got {name!r}')
        return getattr(self, name)

    def forward(self,
                inputs: Dict[str, torch.Tensor],
                data_samples: Optional[SampleList] = None,
                mode: str = 'tensor') -> Union[Dict[str, torch.Tensor], SampleList, torch.Tensor]:
        """mmengine entry point.

        Args:
            inputs: ``dict(imgs=B x 3 x H x W)`` from ``Det3DDataPreprocessor``.
            data_samples: ``Det3DDataSample`` per image (metainfo ``cam2img``, ``img_shape`` and, for
                ``'loss'``, ``is_labeled`` and the labeled samples' ``gt_bev_seg``).
            mode: ``'loss'`` -> the subclass's loss dict; ``'predict'`` / ``'tensor'`` -> the
                ``semi_test_cfg.predict_on`` network's samples with ``pred_bev_seg`` / logits ``B x C x Z x X``.
        """
        if mode == 'loss':
            return self.loss(inputs, data_samples)
        if mode in ('predict', 'tensor'):
            return self.network(self.semi_test_cfg['predict_on'])(inputs, data_samples, mode=mode)
        raise ValueError(f'{type(self).__name__}: invalid mode {mode!r}, expected loss, predict or tensor')

    @abstractmethod
    def loss(self, inputs: Dict[str, torch.Tensor], data_samples: SampleList) -> Dict[str, torch.Tensor]:
        """Loss dict of a mixed labeled / unlabeled batch."""

    # ------------------------------------------------------------------------------------- checkpoints
    def _load_from_state_dict(self, state_dict: dict, prefix: str, local_metadata: dict, strict: bool,
                              missing_keys: List[str], unexpected_keys: List[str], error_msgs: List[str]) -> None:
        """Hand a single-network checkpoint (keys under ``prefix``, none under a network name) to
        :meth:`_load_single_network` before the usual loading."""
        own = [key for key in state_dict if key.startswith(prefix)]
        if own and not any(key[len(prefix):].startswith(f'{name}.') for key in own for name in self.network_names):
            self._load_single_network(state_dict, prefix, own)
        super()._load_from_state_dict(state_dict, prefix, local_metadata, strict, missing_keys, unexpected_keys,
                                      error_msgs)

    def _load_single_network(self, state_dict: dict, prefix: str, keys: List[str]) -> None:
        """Warm start: move each of ``keys`` (a ``BEVSegmentor`` 's, under ``prefix``) to both networks, in place."""
        for key in keys:
            value = state_dict.pop(key)
            for name in self.network_names:
                state_dict[f'{prefix}{name}.{key[len(prefix):]}'] = value
