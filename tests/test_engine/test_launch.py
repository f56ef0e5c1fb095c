"""The tools' process-group shutdown: a distributed train or test ends with its gloo group destroyed, also when
the tool exits with an error, so no rank aborts at interpreter exit after its work is done."""
import gc
import weakref

import pytest
import torch
import torch.distributed as torch_dist
from torch.nn.parallel import DistributedDataParallel

from projects.SemiBEVSeg.semibevseg.engine import distributed_process_group_closed_at_exit


def start_single_process_group(tmp_path) -> None:
    torch_dist.init_process_group(backend='gloo', init_method=f'file://{tmp_path / "store"}', rank=0, world_size=1)


def test_group_is_destroyed_when_the_work_ends(tmp_path) -> None:
    with distributed_process_group_closed_at_exit():
        start_single_process_group(tmp_path)
        assert torch_dist.is_initialized()
    assert not torch_dist.is_initialized()


def test_group_is_destroyed_when_the_tool_exits_with_an_error(tmp_path) -> None:
    with pytest.raises(SystemExit, match='error: checkpoint not found'):
        with distributed_process_group_closed_at_exit():
            start_single_process_group(tmp_path)
            raise SystemExit('error: checkpoint not found')
    assert not torch_dist.is_initialized()


def test_without_a_group_nothing_happens() -> None:
    with distributed_process_group_closed_at_exit():
        assert not torch_dist.is_initialized()
    assert not torch_dist.is_initialized()


def test_model_wrapper_in_a_reference_cycle_is_freed_while_the_group_lives(tmp_path) -> None:
    """As the Runner's cycles keep its DDP wrapper (and the group its reducer holds) past the tool's main."""
    group_alive_when_freed = []
    gc.disable()  # no automatic collection: only the context manager's may free the cycle
    try:
        with distributed_process_group_closed_at_exit():
            start_single_process_group(tmp_path)
            wrapper = DistributedDataParallel(torch.nn.Linear(2, 1))
            wrapper.cycle = [wrapper]
            weakref.finalize(wrapper, lambda: group_alive_when_freed.append(torch_dist.is_initialized()))
            del wrapper
            assert group_alive_when_freed == []
    finally:
        gc.enable()
    assert group_alive_when_freed == [True] and not torch_dist.is_initialized()
