"""The labeled and the unlabeled subset of a semi-supervised run, checked to be a proper split."""
from typing import Any, List, Sequence, Union

from mmdet3d.registry import DATASETS
from mmengine.dataset import BaseDataset, ConcatDataset


@DATASETS.register_module()
class LabeledUnlabeledDataset(ConcatDataset):
    """``ConcatDataset([labeled, unlabeled])`` for ``mmdet.MultiSourceSampler(source_ratio=[1, 1])``.

    Refuses, naming the info files, a labeled subset that is empty or does not carry labels, an empty
    unlabeled subset, and subsets that share a camera sample (``sample_data_token``): a labeled image in
    the unlabeled stream would leak supervision into the consistency losses and break the label ratio.

    Args:
        datasets: ``[labeled, unlabeled]`` dataset configs or datasets.
        **kwargs: Passed to :class:`mmengine.dataset.ConcatDataset` (``lazy_init``, ``ignore_keys``).
    """

    def __init__(self, datasets: Sequence[Union[BaseDataset, dict]], **kwargs: Any) -> None:
        if len(datasets) != 2:
            raise ValueError(f'LabeledUnlabeledDataset takes [labeled, unlabeled], got {len(datasets)} datasets')
        # Built here so that an empty subset is named before ConcatDataset fails on it anonymously.
        labeled, unlabeled = [DATASETS.build(dataset) if isinstance(dataset, dict) else dataset for dataset in datasets]
        for role, dataset, expects_labels in (('labeled', labeled, True), ('unlabeled', unlabeled, False)):
            name = getattr(dataset, 'ann_file', type(dataset).__name__)
            if len(dataset) == 0:
                raise ValueError(f'the {role} subset {name} is empty')
            if getattr(dataset, 'with_label', expects_labels) != expects_labels:
                raise ValueError(f'the {role} subset {name} must be built with with_label={expects_labels}')
        super().__init__([labeled, unlabeled], **kwargs)
        shared = sorted(set(self._tokens(labeled)) & set(self._tokens(unlabeled)))
        if shared:
            raise ValueError(f'labeled subset {labeled.ann_file} and unlabeled subset {unlabeled.ann_file} share '
                             f'{len(shared)} camera samples, e.g. {shared[:3]}; write them with '
                             'tools/misc/split_labeled.py')

    @staticmethod
    def _tokens(dataset: BaseDataset) -> List[str]:
        return [dataset.get_data_info(index)['sample_data_token'] for index in range(len(dataset))]
