"""Cross pseudo supervision (CPS) for BEV segmentation: two networks trained on each other's hard labels."""
from contextlib import contextmanager
from typing import Dict, Iterator, List, Optional

import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample

from .bev_segmentor import BEVSegmentor
from .mixed_batch import split_batch, supervised_losses
from .two_network_segmentor import TwoNetworkSegmentor

SampleList = List[Det3DDataSample]


@contextmanager
def forked_random_stream(seed: int, device: torch.device) -> Iterator[None]:
    """Run the block on torch's random stream seeded with ``seed``, then restore the global stream.

    Forks the CPU stream and, for a CUDA ``device``, that device's stream (mmengine initialises weights
    after moving the model to its device).
    """
    devices = [device.index if device.index is not None else torch.cuda.current_device()] \
        if device.type == 'cuda' else []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(seed)
        yield


@MODELS.register_module()
class CPSSegmentor(TwoNetworkSegmentor):
    """Two ``BEVSegmentor`` s of one config, independently initialised (Chen et al., CVPR 2021).

    One training step on a batch mixing labeled and unlabeled samples (metainfo ``is_labeled``): both
    networks see the labeled and the unlabeled images (their own K, no perturbation: the two
    initialisations are the only source of disagreement). Each gets its supervised loss on the labeled
    images (``sup_1_<head loss>``, ``sup_2_<head loss>``) and, on the unlabeled images, the
    ``pseudo_label_loss`` (a :class:`BEVPseudoLabelLoss`, per-class sigmoid threshold, multi-label)
    against the *other* network's detached probabilities: ``loss_cps_1`` trains network 1 on network 2's
    pseudo-labels and ``loss_cps_2`` the reverse.

    Evaluation: ``semi_test_cfg.predict_on`` picks the network for ``predict`` / ``tensor`` (a plain
    ``ValLoop``; set it to ``'network_2'`` to evaluate the other one). The default is ``network_1``: it is
    built and initialised with the run's global random stream exactly as a lone ``BEVSegmentor`` of the
    same config and seed, so it starts from the sup-only baseline's weights and the comparison with
    sup-only differs only in training; ``network_2`` is built and initialised on a forked stream seeded
    from the run's seed (``torch.initial_seed() + 1``), which leaves the global stream untouched. Both are
    trained the same way, so neither is expected to be better.

    A supervised ``BEVSegmentor`` checkpoint is refused with a clear error rather than copied into both
    networks (unlike :class:`TwoNetworkSegmentor`'s warm start): identical networks would give CPS nothing
    to exchange.

    Args:
        segmentor: ``BEVSegmentor`` config, built twice.
        pseudo_label_loss: :class:`BEVPseudoLabelLoss` config; ``loss_weight`` is the CPS weight (1e-3).
        semi_train_cfg: ``sup_weight`` (1.0) scales the supervised losses.
        semi_test_cfg: ``predict_on``: ``'network_1'`` (default) or ``'network_2'``.
        data_preprocessor: ``mmdet3d.Det3DDataPreprocessor`` config (the segmentor's own is unused).
        init_cfg: mmengine initialisation config.
    """

    network_names = ('network_1', 'network_2')

    def __init__(self,
                 segmentor: dict,
                 pseudo_label_loss: dict = dict(
                     type='BEVPseudoLabelLoss', threshold=0.5, criterion='bce', loss_weight=1e-3),
                 semi_train_cfg: Optional[dict] = None,
                 semi_test_cfg: Optional[dict] = None,
                 data_preprocessor: Optional[dict] = None,
                 init_cfg: Optional[dict] = None) -> None:
        super().__init__(
            semi_train_cfg=semi_train_cfg,
            semi_test_cfg=semi_test_cfg,
            data_preprocessor=data_preprocessor,
            init_cfg=init_cfg)
        self.network_1: BEVSegmentor = MODELS.build(segmentor)
        self.network_2_seed = (torch.initial_seed() + 1) % 2**63
        with forked_random_stream(self.network_2_seed, torch.device('cpu')):
            self.network_2: BEVSegmentor = MODELS.build(segmentor)
        self.pseudo_label_loss = MODELS.build(pseudo_label_loss)

    def init_weights(self) -> None:
        """Initialise network 1 on the global random stream, network 2 on its own forked stream."""
        self.network_1.init_weights()
        device = next(self.network_2.parameters()).device
        with forked_random_stream(self.network_2_seed + 1, device):
            self.network_2.init_weights()

    def loss(self, inputs: Dict[str, torch.Tensor], data_samples: SampleList) -> Dict[str, torch.Tensor]:
        """Loss dict of a mixed batch: ``sup_1_*``, ``sup_2_*``, ``loss_cps_1``, ``loss_cps_2``."""
        imgs = inputs['imgs']
        labeled, unlabeled = split_batch(data_samples)
        cam2img, img_shape = BEVSegmentor.camera_inputs(data_samples, imgs.device)
        order = labeled + unlabeled
        num_labeled = len(labeled)
        logits = [
            network.forward_bev(imgs[order], cam2img[order], img_shape)['logits']
            for network in (self.network_1, self.network_2)
        ]  # each (L + U) x C x Z x X

        losses = {}
        if labeled:
            labeled_samples = [data_samples[i] for i in labeled]
            for index, (network, network_logits) in enumerate(zip((self.network_1, self.network_2), logits), 1):
                losses.update(
                    supervised_losses(
                        network.head,
                        network_logits[:num_labeled],
                        labeled_samples,
                        self.semi_train_cfg['sup_weight'],
                        prefix=f'sup_{index}_'))
        if unlabeled:
            probs = [network_logits[num_labeled:].detach().sigmoid() for network_logits in logits]
            losses['loss_cps_1'] = self.pseudo_label_loss(logits[0][num_labeled:], probs[1])
            losses['loss_cps_2'] = self.pseudo_label_loss(logits[1][num_labeled:], probs[0])
        return losses

    def _load_single_network(self, state_dict: dict, prefix: str, keys: List[str]) -> None:
        """Refuse a single-network checkpoint (keys under ``prefix`` without ``network_1.`` / ``network_2.``)."""
        raise ValueError(f'CPSSegmentor: the checkpoint holds one network (e.g. key {keys[0][len(prefix):]!r}, no '
                         "'network_1.' / 'network_2.' prefix); CPS trains two independently initialised "
                         'networks, so it does not warm-start both from the same weights. Train CPS without '
                         'load_from, or load a CPSSegmentor checkpoint')
