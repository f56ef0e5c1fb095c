"""EMAWarmupMeanTeacherHook: the reference's EMA ramp, checked against its closed form and across a resume."""
import copy
from types import SimpleNamespace
from typing import Dict, List

import pytest
import torch
from mmengine.hooks import Hook
from mmengine.logging import MessageHub
from mmengine.model import BaseModel
from torch import nn

from projects.SemiBEVSeg.semibevseg.engine import EMAWarmupMeanTeacherHook


class TeacherStudent(nn.Module):
    """The two attributes the hook reads: a student and a teacher of one architecture (with BatchNorm)."""

    def __init__(self) -> None:
        super().__init__()
        self.student = nn.Sequential(nn.Linear(3, 4), nn.BatchNorm1d(4))
        self.teacher = copy.deepcopy(self.student)


def float_state(module: nn.Module) -> Dict[str, torch.Tensor]:
    return {key: value.detach().clone() for key, value in module.state_dict().items() if value.is_floating_point()}


def randomise_(module: nn.Module, generator: torch.Generator) -> None:
    """A new 'student after the optimiser step': every parameter and float buffer redrawn."""
    with torch.no_grad():
        for value in module.state_dict().values():
            if value.is_floating_point():
                value.copy_(torch.randn(value.shape, generator=generator))


def fake_runner(model: nn.Module, iteration: int) -> SimpleNamespace:
    return SimpleNamespace(model=model, iter=iteration, message_hub=MessageHub.get_instance('ema-ramp-test'))


def run_steps(hook: EMAWarmupMeanTeacherHook, model: TeacherStudent, first: int, last: int,
              generator: torch.Generator) -> List[Dict[str, torch.Tensor]]:
    """Iterations ``first .. last - 1``: new student weights, then the hook; returns the students seen."""
    students = []
    for iteration in range(first, last):
        randomise_(model.student, generator)
        students.append(float_state(model.student))
        hook.after_train_iter(fake_runner(model, iteration), batch_idx=iteration)
    return students


def test_decay_is_the_reference_ramp() -> None:
    hook = EMAWarmupMeanTeacherHook(max_decay=0.999)
    assert [hook.decay(t) for t in (1, 2, 3, 9)] == pytest.approx([1 / 2, 2 / 3, 3 / 4, 9 / 10])
    assert hook.decay(999) == pytest.approx(0.999) and hook.decay(10**6) == 0.999
    assert hook.momentum == pytest.approx(0.001)  # mmdet's momentum: the floor of 1 - decay
    with pytest.raises(ValueError, match='max_decay'):
        EMAWarmupMeanTeacherHook(max_decay=1.0)


def test_early_teacher_is_the_running_mean_of_all_student_weights() -> None:
    generator = torch.Generator().manual_seed(0)
    model = TeacherStudent()
    randomise_(model.student, generator)
    hook = EMAWarmupMeanTeacherHook(max_decay=0.9)  # ramp below 0.9 for t < 9
    hook.before_train(fake_runner(model, 0))  # iteration 0: teacher_0 = student_0
    students = [float_state(model.student)] + run_steps(hook, model, 0, 8, generator)
    teacher = float_state(model.teacher)
    for key, value in teacher.items():  # parameters and BatchNorm running statistics alike
        torch.testing.assert_close(value, torch.stack([s[key] for s in students]).mean(0))
    # num_batches_tracked is an integer counter: not averaged.
    assert model.teacher[1].num_batches_tracked.dtype == torch.long


def test_after_the_ramp_the_decay_is_constant() -> None:
    generator = torch.Generator().manual_seed(1)
    model = TeacherStudent()
    hook = EMAWarmupMeanTeacherHook(max_decay=0.75)  # 1 - 1 / (t + 1) reaches 0.75 at t = 3
    hook.before_train(fake_runner(model, 0))
    expected = float_state(model.teacher)
    students = run_steps(hook, model, 0, 7, generator)
    for t, student in enumerate(students, start=1):
        alpha = min(1 - 1 / (t + 1), 0.75)
        expected = {key: alpha * value + (1 - alpha) * student[key] for key, value in expected.items()}
    for key, value in float_state(model.teacher).items():
        torch.testing.assert_close(value, expected[key])
    assert MessageHub.get_instance('ema-ramp-test').get_scalar('train/ema_decay').current() == 0.75


def test_interval_counts_updates() -> None:
    generator = torch.Generator().manual_seed(2)
    model = TeacherStudent()
    hook = EMAWarmupMeanTeacherHook(max_decay=0.999, interval=2)
    hook.before_train(fake_runner(model, 0))
    start = float_state(model.teacher)
    students = run_steps(hook, model, 0, 4, generator)  # updates after iterations 1 and 3 (t = 1, 2)
    for key, value in float_state(model.teacher).items():
        torch.testing.assert_close(value, (start[key] + students[1][key] + students[3][key]) / 3)


def test_skip_buffer_leaves_the_running_statistics() -> None:
    model = TeacherStudent()
    hook = EMAWarmupMeanTeacherHook(skip_buffer=True)
    hook.before_train(fake_runner(model, 0))
    before = model.teacher[1].running_mean.clone()
    run_steps(hook, model, 0, 2, torch.Generator().manual_seed(3))
    torch.testing.assert_close(model.teacher[1].running_mean, before)


# --------------------------------------------------------------------- resume through the real Runner
class ToyTeacherStudentModel(BaseModel):
    """A student trained by SGD on a fixed regression target, a teacher kept by the hook."""

    def __init__(self) -> None:
        super().__init__()
        self.student = nn.Linear(2, 1)
        self.teacher = copy.deepcopy(self.student)
        for parameter in self.teacher.parameters():
            parameter.requires_grad_(False)

    def forward(self, inputs: torch.Tensor, targets: torch.Tensor, mode: str = 'loss'):
        return dict(loss=((self.student(inputs) - targets)**2).mean())


def toy_runner(work_dir, max_iters: int, resume: bool = False):
    from mmengine.runner import Runner

    torch.manual_seed(0)
    inputs = torch.arange(16, dtype=torch.float32).view(8, 2) / 10
    dataset = [dict(inputs=row, targets=row.sum(0, keepdim=True)) for row in inputs]
    return Runner(
        model=ToyTeacherStudentModel(),
        work_dir=str(work_dir),
        train_dataloader=dict(
            dataset=dataset,
            sampler=dict(type='DefaultSampler', shuffle=False),
            batch_size=2,
            collate_fn=dict(type='default_collate')),
        optim_wrapper=dict(optimizer=dict(type='SGD', lr=0.5)),
        train_cfg=dict(by_epoch=False, max_iters=max_iters),
        custom_hooks=[EMAWarmupMeanTeacherHook(max_decay=0.999)],
        default_hooks=dict(checkpoint=dict(type='CheckpointHook', by_epoch=False, interval=3), logger=None),
        resume=resume,
        default_scope='mmengine',
        experiment_name=f'ema-ramp-{work_dir.parent.name}-{work_dir.name}-{max_iters}-{resume}')


def test_resumed_run_continues_the_ramp(tmp_path) -> None:
    straight = toy_runner(tmp_path / 'straight', max_iters=6)
    straight.train()
    expected = float_state(straight.model.teacher)

    first = toy_runner(tmp_path / 'resumed', max_iters=3)  # stops and saves at iteration 3
    first.train()
    teacher_3, students = float_state(first.model.teacher), []
    resumed = toy_runner(tmp_path / 'resumed', max_iters=6, resume=True)
    resumed.register_hook(StudentRecorder(students), priority='LOWEST')
    resumed.train()
    assert resumed.iter == 6
    for key, value in float_state(resumed.model.teacher).items():
        torch.testing.assert_close(value, expected[key])
    # The ramp went on at t = 4, 5, 6; restarting it at t = 1 after the resume would give another teacher.
    restarted = teacher_3
    for t, student in enumerate(students, start=1):
        alpha = 1 - 1 / (t + 1)
        restarted = {key: alpha * value + (1 - alpha) * student[key] for key, value in restarted.items()}
    assert not torch.allclose(restarted['weight'], expected['weight'], atol=1e-4)


class StudentRecorder(Hook):
    """Collects the student's weights after each optimiser step."""

    def __init__(self, students: list) -> None:
        self.students = students

    def after_train_iter(self, runner, batch_idx: int, data_batch=None, outputs=None) -> None:
        self.students.append(float_state(runner.model.student))
