"""Half-labeled / half-unlabeled batches hold their ratio on every rank, and ranks see disjoint samples."""
import itertools
from typing import List

import pytest
from mmdet.datasets.samplers import multi_source_sampler
from mmdet.datasets.samplers.multi_source_sampler import MultiSourceSampler
from torch.utils.data import ConcatDataset

NUM_LABELED, NUM_UNLABELED, BATCH_SIZE = 12, 36, 4


def rank_batches(monkeypatch: pytest.MonkeyPatch, rank: int, world_size: int, num_batches: int) -> List[List[int]]:
    monkeypatch.setattr(multi_source_sampler, 'get_dist_info', lambda: (rank, world_size))
    dataset = ConcatDataset([list(range(NUM_LABELED)), list(range(NUM_UNLABELED))])
    sampler = MultiSourceSampler(dataset, batch_size=BATCH_SIZE, source_ratio=[1, 1], seed=0)
    indices = list(itertools.islice(iter(sampler), num_batches * BATCH_SIZE))
    return [indices[i:i + BATCH_SIZE] for i in range(0, len(indices), BATCH_SIZE)]


@pytest.mark.parametrize('world_size', [1, 2])
def test_every_batch_on_every_rank_is_half_labeled(monkeypatch: pytest.MonkeyPatch, world_size: int) -> None:
    for rank in range(world_size):
        for batch in rank_batches(monkeypatch, rank, world_size, num_batches=10):
            labeled = [index for index in batch if index < NUM_LABELED]
            assert len(labeled) == BATCH_SIZE // 2, (rank, batch)


def test_ranks_draw_disjoint_samples_within_an_epoch(monkeypatch: pytest.MonkeyPatch) -> None:
    # 3 batches x 2 labeled per rank = 6 of the 12 labeled samples per rank: together one labeled epoch.
    seen = [set(itertools.chain.from_iterable(rank_batches(monkeypatch, rank, 2, num_batches=3))) for rank in range(2)]
    labeled = [{index for index in ranks if index < NUM_LABELED} for ranks in seen]
    assert not labeled[0] & labeled[1]
    assert labeled[0] | labeled[1] == set(range(NUM_LABELED))
