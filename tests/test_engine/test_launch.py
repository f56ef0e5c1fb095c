"""The tools' process-group shutdown: a distributed train or test ends with its gloo group destroyed, also when
the tool exits with an error, so no rank aborts at interpreter exit after its work is done."""
import pytest
import torch.distributed as torch_dist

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
