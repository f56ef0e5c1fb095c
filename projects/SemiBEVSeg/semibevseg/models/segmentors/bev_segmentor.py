"""Monocular BEV segmentor: image backbone + neck -> view transformer -> BEV decoder -> multi-label head."""
from typing import Dict, List, Optional, Tuple, Union

import numpy as np
import torch
from mmdet3d.registry import MODELS
from mmdet3d.structures import Det3DDataSample
from mmengine.model import BaseModel
from mmengine.structures import PixelData

from ...engine import NonFiniteLossGuardMixin
from ...structures import check_intrinsics

SampleList = List[Det3DDataSample]


@MODELS.register_module()
class BEVSegmentor(NonFiniteLossGuardMixin, BaseModel):
    """Predicts a ``C x Z x X`` multi-label BEV map from one image and its intrinsics.

    Every part is built from config; the 64 x 98 x 100 BEV feature is exposed through
    :meth:`extract_bev_feature` / :meth:`forward_bev` for the consistency losses.

    Args:
        backbone: Image backbone config (``mmdet.ResNet`` or ``GroupNormResNet``).
        neck: FPN config (``mmdet.FPN`` to P3..P7).
        view_transformer: A :class:`BaseViewTransformer` config.
        decoder: BEV decoder config (``PONTopDownDecoder``).
        head: Head config (``DiceBEVHead``).
        data_preprocessor: ``mmdet3d.Det3DDataPreprocessor`` config.
        test_cfg: ``dict(threshold=0.5)``: probability above which a class is predicted.
        channels_last: Keep convolution weights, images and BEV features in the channels-last memory
            format (``B x H x W x C`` strides), which oneDNN (CPU, AMX) and cuDNN (tensor cores) run
            fastest, especially under bfloat16 / float16 autocast. Shapes and results are unchanged.
        init_cfg: mmengine initialisation config.
    """

    def __init__(self,
                 backbone: dict,
                 neck: dict,
                 view_transformer: dict,
                 decoder: dict,
                 head: dict,
                 data_preprocessor: Optional[dict] = None,
                 test_cfg: Optional[dict] = None,
                 channels_last: bool = False,
                 init_cfg: Optional[dict] = None) -> None:
        super().__init__(data_preprocessor=data_preprocessor, init_cfg=init_cfg)
        self.backbone = MODELS.build(backbone)
        self.neck = MODELS.build(neck)
        self.view_transformer = MODELS.build(view_transformer)
        self.decoder = MODELS.build(decoder)
        self.head = MODELS.build(head)
        self.test_cfg = {'threshold': 0.5, **(test_cfg or {})}
        self.memory_format = torch.channels_last if channels_last else torch.contiguous_format
        # Initialisers and checkpoint loading copy into the parameters in place, keeping this layout.
        self.to(memory_format=self.memory_format)

    # ----------------------------------------------------------------------------------------------- parts
    def extract_image_features(self, imgs: torch.Tensor) -> List[torch.Tensor]:
        """``B x 3 x H x W`` normalised images -> FPN levels, finest first, each ``B x C x H_l x W_l``."""
        return list(self.neck(self.backbone(imgs.contiguous(memory_format=self.memory_format))))

    def extract_bev_feature(self, imgs: torch.Tensor, cam2img: torch.Tensor, img_shape: Tuple[int,
                                                                                              int]) -> torch.Tensor:
        """Images + intrinsics -> ``B x 64 x 98 x 100`` BEV feature.

        Args:
            imgs: ``B x 3 x H x W``.
            cam2img: ``B x 3 x 3`` intrinsics of ``imgs``.
            img_shape: ``(H, W)`` of the network input.
        """
        return self.view_transformer(self.extract_image_features(imgs), cam2img, img_shape)

    def decode_bev(self, bev_feature: torch.Tensor) -> torch.Tensor:
        """``B x 64 x 98 x 100`` BEV feature -> ``B x 14 x 196 x 200`` float32 logits.

        Under autocast the decoder runs in bfloat16 / float16; the logits are returned in float32 so that
        the losses' sigmoid and reductions over ~40,000 cells, the consistency targets and the metric's
        threshold are computed in full precision.
        """
        return self.head(self.decoder(bev_feature.contiguous(memory_format=self.memory_format))).float()

    def forward_bev(self, imgs: torch.Tensor, cam2img: torch.Tensor, img_shape: Tuple[int,
                                                                                      int]) -> Dict[str, torch.Tensor]:
        """Both outputs of one pass: ``dict(bev_feature=B x 64 x 98 x 100, logits=B x 14 x 196 x 200)``."""
        bev_feature = self.extract_bev_feature(imgs, cam2img, img_shape)
        return dict(bev_feature=bev_feature, logits=self.decode_bev(bev_feature))

    # ------------------------------------------------------------------------------------- sample fields
    @staticmethod
    def camera_inputs(data_samples: SampleList,
                      device: Union[str, torch.device] = 'cpu') -> Tuple[torch.Tensor, Tuple[int, int]]:
        """``cam2img`` (``B x 3 x 3`` float32) and the common ``img_shape`` from the samples' metainfo.

        Raises:
            ValueError: if a sample lacks ``cam2img`` / ``img_shape`` or the image shapes differ (every
                input of a config is resized to one size, so a batch flip is each image's flip).
        """
        matrices, shapes = [], []
        for index, sample in enumerate(data_samples):
            for key in ('cam2img', 'img_shape'):
                if key not in sample.metainfo:
                    raise ValueError(f'data sample {index} ({sample.metainfo.get("img_path", "?")}) has no '
                                     f'metainfo {key!r}; PackBEVSegInputs must pack it')
            K = np.asarray(sample.metainfo['cam2img'], dtype=np.float64)[:3, :3]
            check_intrinsics(K, f'data sample {index} cam2img')
            matrices.append(K)
            shapes.append(tuple(int(v) for v in sample.metainfo['img_shape'][:2]))
        if len(set(shapes)) != 1:
            raise ValueError(f'BEVSegmentor needs one img_shape per batch, got {shapes}; resize every input '
                             'of the pipeline to the same size')
        return torch.as_tensor(np.stack(matrices), dtype=torch.float32, device=device), shapes[0]

    @staticmethod
    def ground_truth(data_samples: SampleList) -> Tuple[torch.Tensor, torch.Tensor]:
        """Stacked ``gt_bev_seg``: labels ``B x C x Z x X`` bool and validity ``B x 1 x Z x X`` bool."""
        labels, valid = [], []
        for index, sample in enumerate(data_samples):
            if 'gt_bev_seg' not in sample:
                raise ValueError(f'data sample {index} ({sample.metainfo.get("img_path", "?")}) has no '
                                 'gt_bev_seg; the loss needs labeled samples')
            labels.append(sample.gt_bev_seg.label.bool())
            valid.append(sample.gt_bev_seg.valid.bool())
        return torch.stack(labels), torch.stack(valid)

    # ---------------------------------------------------------------------------------------------- modes
    def forward(self,
                inputs: Dict[str, torch.Tensor],
                data_samples: Optional[SampleList] = None,
                mode: str = 'tensor') -> Union[Dict[str, torch.Tensor], SampleList, torch.Tensor]:
        """mmengine entry point.

        Args:
            inputs: ``dict(imgs=B x 3 x H x W)`` from ``Det3DDataPreprocessor``.
            data_samples: ``Det3DDataSample`` per image with metainfo ``cam2img`` and ``img_shape``
                (and ``gt_bev_seg`` for ``'loss'``).
            mode: ``'loss'`` -> loss dict, ``'predict'`` -> samples with ``pred_bev_seg``, ``'tensor'`` ->
                logits ``B x C x Z x X``.
        """
        if mode == 'loss':
            return self.loss(inputs, data_samples)
        if mode == 'predict':
            return self.predict(inputs, data_samples)
        if mode == 'tensor':
            return self._forward(inputs, data_samples)
        raise ValueError(f'BEVSegmentor: invalid mode {mode!r}, expected loss, predict or tensor')

    def _run(self, inputs: Dict[str, torch.Tensor], data_samples: SampleList) -> Dict[str, torch.Tensor]:
        if data_samples is None:
            raise ValueError('BEVSegmentor needs data_samples: their cam2img and img_shape drive the view '
                             'transformer')
        imgs = inputs['imgs']
        cam2img, img_shape = self.camera_inputs(data_samples, imgs.device)
        return self.forward_bev(imgs, cam2img, img_shape)

    def loss(self, inputs: Dict[str, torch.Tensor], data_samples: SampleList) -> Dict[str, torch.Tensor]:
        """Supervised loss dict (``loss_dice`` or ``loss_bce``) of a labeled batch."""
        logits = self._run(inputs, data_samples)['logits']
        labels, valid = self.ground_truth(data_samples)
        return self.head.loss(logits, labels.to(logits.device), valid.to(logits.device))

    def predict(self, inputs: Dict[str, torch.Tensor], data_samples: SampleList) -> SampleList:
        """Set ``pred_bev_seg = PixelData(probs=C x Z x X float, label=C x Z x X bool)`` on each sample."""
        logits = self._run(inputs, data_samples)['logits']
        return self.add_predictions(logits, data_samples)

    def add_predictions(self, logits: torch.Tensor, data_samples: SampleList) -> SampleList:
        """Write probabilities and thresholded labels of ``B x C x Z x X`` logits into the samples."""
        probs, labels = self.head.predict(logits, self.test_cfg['threshold'])
        for sample, sample_probs, sample_labels in zip(data_samples, probs, labels):
            sample.pred_bev_seg = PixelData(probs=sample_probs, label=sample_labels)
        return data_samples

    def _forward(self, inputs: Dict[str, torch.Tensor], data_samples: Optional[SampleList] = None) -> torch.Tensor:
        """Raw logits ``B x C x Z x X``."""
        return self._run(inputs, data_samples)['logits']
