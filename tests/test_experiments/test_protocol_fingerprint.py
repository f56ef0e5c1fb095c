"""The protocol's run fingerprint: what the Runner builds counts, how the config files spell it does not."""
from mmengine.config import Config

from projects.SemiBEVSeg.semibevseg.experiments import config_fingerprint

RUN = dict(
    model=dict(type='BEVSegmentor', backbone=dict(depth=18)),
    train_cfg=dict(type='IterBasedTrainLoop', max_iters=1600, val_interval=200),
    train_dataloader=dict(batch_size=2, dataset=dict(pipeline=[dict(type='LoadBEVImage')])),
    randomness=dict(seed=0),
    work_dir='results/protocol/sup-only_0.1_seed0')


def test_renamed_helper_variables_keep_the_fingerprint() -> None:
    before = Config(dict(RUN, input_size=(256, 144), train_pipeline=[dict(type='LoadBEVImage')]))
    after = Config(dict(RUN, protocol_input_size=(256, 144), conjoint_rotation=dict(type='ConjointRotation')))
    assert config_fingerprint(before) == config_fingerprint(after)


def test_where_the_run_lives_does_not_count() -> None:
    moved = Config(dict(RUN, work_dir='/elsewhere', resume=True, load_from='x.pth', launcher='pytorch'))
    assert config_fingerprint(moved) == config_fingerprint(Config(RUN))


def test_a_change_of_what_is_built_changes_the_fingerprint() -> None:
    reference = config_fingerprint(Config(RUN))
    assert config_fingerprint(Config(dict(RUN, train_cfg=dict(RUN['train_cfg'], max_iters=800)))) != reference
    assert config_fingerprint(Config(dict(RUN, randomness=dict(seed=1)))) != reference
    assert config_fingerprint(Config(dict(RUN, model=dict(RUN['model'], backbone=dict(depth=50))))) != reference
    assert config_fingerprint(Config(dict(RUN, custom_imports=dict(imports=['x'])))) != reference
