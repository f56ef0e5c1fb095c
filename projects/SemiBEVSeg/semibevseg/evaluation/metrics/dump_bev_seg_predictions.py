"""``tools/test.py --out``: the predictions of every test sample, pickled, as mmdet's ``DumpDetResults`` does."""
import pickle
from typing import Dict, List, Optional, Sequence

import numpy as np
import torch
from mmdet3d.registry import METRICS
from mmengine.evaluator import BaseMetric
from mmengine.logging import print_log

from ...fileio import open_atomic

PICKLE_SUFFIXES = ('.pkl', '.pickle')


def _field(element, key: str):
    return element[key] if isinstance(element, dict) else getattr(element, key)


def _numpy(value) -> np.ndarray:
    return value.detach().cpu().numpy() if isinstance(value, torch.Tensor) else np.asarray(value)


def load_bev_predictions(path: str) -> List[dict]:
    """Read a file written by :class:`DumpBEVSegPredictions`, unpacking each ``pred_label`` to ``C x Z x X`` bool.

    Raises:
        ValueError: the file is not such a dump (the message names it).
    """
    with open(path, 'rb') as handle:
        content = pickle.load(handle)
    if not isinstance(content, dict) or content.get('format') != DumpBEVSegPredictions.FORMAT:
        raise ValueError(f'{path} is not a BEV prediction dump of tools/test.py --out')
    predictions = []
    for item in content['predictions']:
        item = dict(item)
        shape = tuple(item.pop('pred_label_shape'))
        bits = np.unpackbits(item['pred_label'], count=int(np.prod(shape)))
        item['pred_label'] = bits.reshape(shape).astype(bool)
        predictions.append(item)
    return predictions


@METRICS.register_module()
class DumpBEVSegPredictions(BaseMetric):
    """Collect each sample's BEV prediction over all ranks and pickle them to one file; adds no metric.

    The file holds ``dict(format=..., class_names=..., predictions=[...])``, one entry per sample in dataset
    order: ``img_path``, ``sample_data_token`` (when the sample has one), ``cam2img``, ``pred_label`` packed
    with ``np.packbits`` (``pred_label_shape`` gives ``C x Z x X``; 1/8 of a byte per cell, so the 35,886
    nuScenes val images need 2.5 GB) and, with ``with_probs``, ``pred_probs`` as float16. Read it back with
    :func:`load_bev_predictions`. The file is written through a temporary file and a rename: it is either
    complete or absent.

    Args:
        out_file_path: ``.pkl`` / ``.pickle`` file to write.
        with_probs: Also store per-class probabilities (``C x Z x X`` float16, 1.1 MB per sample).
        class_names: Stored with the predictions; ``None`` reads them from the dataset meta.
        collect_device: ``'cpu'`` or ``'gpu'`` for gathering across ranks.
    """

    FORMAT = 'semibevseg-bev-predictions-v1'
    default_prefix: Optional[str] = None

    def __init__(self,
                 out_file_path: str,
                 with_probs: bool = False,
                 class_names: Optional[Sequence[str]] = None,
                 collect_device: str = 'cpu') -> None:
        super().__init__(collect_device=collect_device)
        if not str(out_file_path).endswith(PICKLE_SUFFIXES):
            raise ValueError(f'DumpBEVSegPredictions.out_file_path must end with .pkl or .pickle, got '
                             f'{out_file_path!r}')
        self.out_file_path = str(out_file_path)
        self.with_probs = with_probs
        self.class_names = None if class_names is None else tuple(class_names)

    def process(self, data_batch: dict, data_samples: Sequence[dict]) -> None:
        """Keep the compact prediction of every sample (dicts, as mmengine's Evaluator passes them)."""
        for sample in data_samples:
            if 'pred_bev_seg' not in sample:
                raise ValueError(f'DumpBEVSegPredictions: sample {sample.get("img_path", "?")} has no '
                                 'pred_bev_seg; the model must be a BEV segmentor in predict mode')
            pred = sample['pred_bev_seg']
            label = _numpy(_field(pred, 'label')).astype(bool)
            item = dict(
                img_path=sample.get('img_path'), pred_label=np.packbits(label, axis=None), pred_label_shape=label.shape)
            for key in ('sample_data_token', 'sample_idx', 'cam2img'):
                if sample.get(key) is not None:
                    item[key] = sample[key]
            if self.with_probs:
                if 'probs' not in pred:
                    raise ValueError('DumpBEVSegPredictions(with_probs=True) needs pred_bev_seg.probs')
                item['pred_probs'] = _numpy(_field(pred, 'probs')).astype(np.float16)
            self.results.append(item)

    def compute_metrics(self, results: List[dict]) -> Dict[str, float]:
        """Write all predictions (rank 0 only; mmengine calls this there) and return no metric."""
        class_names = self.class_names or tuple((self.dataset_meta or {}).get('classes', ()))
        content = dict(format=self.FORMAT, class_names=list(class_names), predictions=results)
        # Streamed: the pickled predictions can be as large as the results held in memory.
        with open_atomic(self.out_file_path) as stream:
            pickle.dump(content, stream, protocol=pickle.HIGHEST_PROTOCOL)
        print_log(f'wrote the predictions of {len(results)} samples to {self.out_file_path}', logger='current')
        return {}
