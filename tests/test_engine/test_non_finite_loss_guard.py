"""A NaN loss term stops training before the optimizer step (naming the term and the iteration) or, when
configured, skips the step; either way the weights and the EMA teacher stay finite."""
import copy
import os

import pytest
import torch
from mmengine.dataset import DefaultSampler
from mmengine.model import BaseModel
from mmengine.runner import Runner
from torch.utils.data import Dataset

import projects.SemiBEVSeg.semibevseg  # noqa: F401
from projects.SemiBEVSeg.semibevseg.engine import NonFiniteLossError, NonFiniteLossGuardMixin

NAN_SAMPLE = 5  # with batches of 2 in order, iteration 3 holds samples 4 and 5


class ProbeDataset(Dataset):

    def __len__(self) -> int:
        return 8

    def __getitem__(self, index: int) -> dict:
        inputs = torch.full((4, ), float(index))
        perturbed = inputs.clone() + 0.1
        if index == NAN_SAMPLE:
            perturbed[0] = float('nan')
        return dict(inputs=inputs, perturbed=perturbed)


class ToyMeanTeacher(NonFiniteLossGuardMixin, BaseModel):
    """Student regression plus a teacher-student consistency term, the structure of the semi segmentor."""

    def __init__(self) -> None:
        super().__init__()
        self.student = torch.nn.Linear(4, 1)
        self.teacher = copy.deepcopy(self.student).requires_grad_(False)

    def forward(self, inputs: torch.Tensor, perturbed: torch.Tensor, mode: str = 'tensor'):
        loss_regression = (self.student(inputs).squeeze(-1) - inputs.sum(-1)).pow(2).mean()
        loss_consistency = (self.student(perturbed) - self.teacher(perturbed)).pow(2).mean()
        return dict(loss_regression=loss_regression, loss_consistency=loss_consistency)


def train(work_dir: str, policy: str) -> Runner:
    torch.manual_seed(0)
    runner = Runner(
        model=ToyMeanTeacher(),
        work_dir=work_dir,
        train_dataloader=dict(
            dataset=ProbeDataset(),
            sampler=dict(type=DefaultSampler, shuffle=False),
            batch_size=2,
            num_workers=0,
            collate_fn=dict(type='default_collate')),
        optim_wrapper=dict(optimizer=dict(type='SGD', lr=1e-3)),
        train_cfg=dict(by_epoch=False, max_iters=4),
        default_hooks=dict(
            checkpoint=dict(type='CheckpointHook', interval=2, by_epoch=False),
            non_finite_loss=dict(type='NonFiniteLossHook', policy=policy)),
        custom_hooks=[dict(type='mmdet.MeanTeacherHook', momentum=0.5, interval=1)],
        default_scope='mmdet3d',
        experiment_name=f'non_finite_{policy}')
    return runner


def assert_finite(module: torch.nn.Module) -> None:
    for name, value in module.state_dict().items():
        assert torch.isfinite(value).all(), name


def test_stop_names_term_and_iteration_and_keeps_the_last_good_state(tmp_path) -> None:
    runner = train(str(tmp_path), 'stop')
    with pytest.raises(NonFiniteLossError, match=r"\['loss_consistency'\] at iteration 3"):
        runner.train()
    assert_finite(runner.model)
    checkpoint = torch.load(os.path.join(str(tmp_path), 'iter_2.pth'), map_location='cpu')
    for name, value in runner.model.state_dict().items():  # nothing of iteration 3 reached the weights
        assert torch.equal(checkpoint['state_dict'][name], value), name
    assert not os.path.exists(os.path.join(str(tmp_path), 'iter_4.pth'))


def test_skip_drops_the_step_counts_it_and_trains_on(tmp_path) -> None:
    runner = train(str(tmp_path), 'skip')
    runner.train()
    assert runner.iter == 4
    assert_finite(runner.model)
    assert runner.message_hub.get_info('skipped_non_finite_steps') == 1


def test_unknown_policy_is_refused() -> None:
    from projects.SemiBEVSeg.semibevseg.engine import NonFiniteLossHook
    with pytest.raises(ValueError, match="'ignore'"):
        NonFiniteLossHook(policy='ignore')
