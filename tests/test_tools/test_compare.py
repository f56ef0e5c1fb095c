"""tools/experiments/compare.py: bad input named, and a stopped protocol resumed run by run, never redone."""
import json
import os
import os.path as osp
import sys
from pathlib import Path

import pytest

from projects.SemiBEVSeg.semibevseg.experiments import (PROTOCOL_METHODS, RESULT_FILE, RUN_RECORD, ProtocolError,
                                                        ProtocolRun, RunOverrides, marked_table, run_config, run_state,
                                                        training_precision)

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
sys.path.insert(0, osp.join(REPO_ROOT, 'tools', 'experiments'))
import compare  # noqa: E402

# Smoke settings: 4 iterations, a checkpoint every 2, two validation and two test images.
SMOKE = ['--iters', '4', '--val-interval', '2', '--val-samples', '2', '--test-samples', '2', '--num-workers', '0']


def _fake_world(root: Path, files=('train', 'val', 'test', 'train_labeled-0.1', 'train_unlabeled-0.1')) -> str:
    """Info files with one sample each: enough for the runner's checks, which never load images."""
    root.mkdir(parents=True, exist_ok=True)
    for name in files:
        with open(root / f'semibevseg_infos_{name}.json', 'w') as stream:
            json.dump(dict(metainfo=dict(split=name.split('_')[0]), data_list=[dict(sample_data_token='x')]), stream)
    return str(root)


def _smoke_overrides(world: str) -> RunOverrides:
    """What compare.py changes in a run's config when it is called with SMOKE on ``world``."""
    return compare.run_overrides(compare.parse_args(['--data-root', world, *SMOKE]))


def _precision_here(world: str, work_dir: str) -> str:
    """The precision sup-only's protocol config trains in on this machine (its optim wrapper pins float32, so
    a CPU with bfloat16 support must not change what a run records)."""
    run = ProtocolRun(PROTOCOL_METHODS['sup-only'], 0.05, 0)
    return training_precision(run_config(run, REPO_ROOT, work_dir, _smoke_overrides(world)))[0]


def _error(argv) -> str:
    with pytest.raises(SystemExit) as raised:
        compare.main(argv)
    return str(raised.value.code)


def test_unknown_method_is_named_with_the_known_ones(tmp_path: Path) -> None:
    message = _error(['--methods', 'sup-only', 'fixmatch', '--data-root', _fake_world(tmp_path / 'w')])
    assert "unknown method 'fixmatch'" in message and 'semibevseg' in message


@pytest.mark.parametrize('flag', ['--seeds', '--methods', '--ratios'])
def test_an_empty_list_is_refused_naming_it(tmp_path: Path, flag: str) -> None:
    assert f'the list of {flag[2:]} is empty' in _error([flag, '--data-root', _fake_world(tmp_path / 'w')])


def test_missing_world_is_named(tmp_path: Path) -> None:
    missing = str(tmp_path / 'no-world')
    assert f'world not found: {missing!r}' in _error(['--data-root', missing, '--ratios', '0.1'])
    # A world converted without test scenes: the test info file is named, with the flag that makes it.
    world = _fake_world(tmp_path / 'two-way', files=('train', 'val', 'train_labeled-0.1', 'train_unlabeled-0.1'))
    message = _error(['--data-root', world, '--ratios', '0.1'])
    assert 'semibevseg_infos_test.json' in message and '--test-scenes' in message


def test_results_document_without_its_table_is_refused_before_training(tmp_path: Path) -> None:
    world, document = _fake_world(tmp_path / 'w'), tmp_path / 'notes.md'
    message = _error(['--data-root', world, '--ratios', '0.1', '--results-doc', str(document)])
    assert f'--results-doc {document}: no such file' in message
    document.write_text('# Notes without the markers\n')
    argv = ['--data-root', world, '--ratios', '0.1', '--work-dir', str(tmp_path / 'protocol')]
    message = _error([*argv, '--results-doc', str(document)])
    assert str(document) in message and '<!-- protocol-table: ... -->' in message
    assert not osp.exists(tmp_path / 'protocol')
    # Of several documents, the one that cannot take the tables is named, whichever place it has.
    ready = tmp_path / 'ready.md'
    ready.write_text('<!-- protocol-table: t -->\n<!-- /protocol-table -->\n'
                     '<!-- protocol-steps-table: t -->\n<!-- /protocol-steps-table -->\n')
    message = _error([*argv, '--results-doc', str(ready), str(document)])
    assert str(document) in message and str(ready) not in message
    assert not osp.exists(tmp_path / 'protocol')


def test_ratio_without_split_file_or_config_is_named(tmp_path: Path) -> None:
    world = _fake_world(tmp_path / 'w')
    message = _error(['--data-root', world, '--ratios', '0.05'])
    assert 'label ratio 0.05 has no split file' in message and 'semibevseg_infos_train_labeled-0.05.json' in message
    assert 'split_labeled.py' in message
    message = _error(['--data-root', world, '--ratios', '0.2'])
    assert "method 'sup-only' has no config for label ratio 0.2" in message


def test_every_method_has_a_config_per_default_ratio() -> None:
    for method in PROTOCOL_METHODS.values():
        for ratio in (0.05, 0.1):
            assert osp.isfile(method.config_path(ratio, REPO_ROOT)), (method.name, ratio)


def test_work_dir_of_another_config_is_refused(tmp_path: Path) -> None:
    world = _fake_world(tmp_path / 'w')
    run = ProtocolRun(PROTOCOL_METHODS['sup-only'], 0.1, 0)
    cfg = run_config(run, REPO_ROOT, str(tmp_path / 'run'), RunOverrides(data_root=world, max_iters=4, val_samples=1))
    os.makedirs(cfg.work_dir)
    with open(osp.join(cfg.work_dir, RUN_RECORD), 'w') as stream:
        json.dump(dict(fingerprint='0' * 64), stream)
    with pytest.raises(ProtocolError, match='holds a run of another config'):
        run_state(cfg, 'f' * 64)


@pytest.fixture(scope='module')
def three_way_world(tmp_path_factory: pytest.TempPathFactory) -> str:
    """3 scenes (train / val / test) x 3 keyframes, converted, with the 5 % split (2 labeled keyframes)."""
    from projects.SemiBEVSeg.semibevseg.datasets.converters import convert_nuscenes, split_labeled
    from projects.SemiBEVSeg.semibevseg.datasets.synthetic import generate_synthetic_world
    root = str(tmp_path_factory.mktemp('three-way-world'))
    generate_synthetic_world(root, num_scenes=3, samples_per_scene=3, seed=0, val_scenes=1, test_scenes=1)
    convert_nuscenes(root, 'v1.0-mini', root, workers=1, progress=False)
    split_labeled(osp.join(root, 'semibevseg_infos_train.json'), [0.05])
    return root


def _val_iters(work_dir: str) -> list:
    """Validation iterations per training session (one ``<timestamp>/vis_data/scalars.json`` each)."""
    sessions = []
    for name in sorted(os.listdir(work_dir)):
        path = osp.join(work_dir, name, 'vis_data', 'scalars.json')
        if osp.isfile(path):
            with open(path) as stream:
                sessions.append([record['step'] for record in map(json.loads, stream) if 'mIoU' in record])
    return sessions


def _stopped_after_iteration_two(argv: list, monkeypatch: pytest.MonkeyPatch) -> None:
    """Run compare.py with ``argv`` until training stops, as a killed process would, after iteration 2."""
    from mmengine.runner import IterBasedTrainLoop
    original = IterBasedTrainLoop.run_iter

    def stopped_after_two(loop, data_batch) -> None:
        if loop.iter == 2:
            raise KeyboardInterrupt('stopped after iteration 2')
        original(loop, data_batch)

    monkeypatch.setattr(IterBasedTrainLoop, 'run_iter', stopped_after_two)
    with pytest.raises(KeyboardInterrupt):
        compare.main(argv)
    monkeypatch.undo()


def test_stopped_run_resumes_and_finished_run_is_skipped(three_way_world: str, tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    work_dir = str(tmp_path / 'protocol')
    argv = [
        '--methods', 'sup-only', '--ratios', '0.05', '--seeds', '0', '--data-root', three_way_world, '--work-dir',
        work_dir, *SMOKE
    ]
    run_dir = osp.join(work_dir, 'sup-only_0.05_seed0')

    # Session 1 stops (as a killed process would) after the checkpoint of iteration 2.
    _stopped_after_iteration_two(argv, monkeypatch)
    assert osp.isfile(osp.join(run_dir, 'iter_2.pth')) and not osp.exists(osp.join(run_dir, 'iter_4.pth'))
    assert not osp.exists(osp.join(run_dir, RESULT_FILE)) and not osp.exists(osp.join(work_dir, 'results.json'))

    # The run records the precision it trains in here; a machine that would continue it in another precision is
    # refused, and the run is left as it was.
    here = _precision_here(three_way_world, run_dir)
    record_path = osp.join(run_dir, RUN_RECORD)
    with open(record_path) as stream:
        record = json.load(stream)
    assert record['precision'] == here
    other = 'float32' if here == 'bfloat16' else 'bfloat16'
    with open(record_path, 'w') as stream:
        json.dump(dict(record, precision=other), stream)
    message = _error(argv)
    assert f'sup-only_0.05_seed0 trained in {other}' in message and 'never continued in another precision' in message
    assert not osp.exists(osp.join(run_dir, 'iter_4.pth'))
    with open(record_path, 'w') as stream:
        json.dump(record, stream)

    # Session 2 resumes from iteration 2: validation at 4 only (2 is not redone), then the tests.
    capsys.readouterr()
    compare.main(argv)
    out = capsys.readouterr().out
    assert 'partial: 1' in out and 'resuming from its last checkpoint' in out
    assert _val_iters(run_dir) == [[2], [4]]
    with open(osp.join(run_dir, RESULT_FILE)) as stream:
        result = json.load(stream)
    assert result['resumed'] and result['final']['iter'] == 4 and result['final']['checkpoint'].endswith('iter_4.pth')
    assert result['precision'] == here
    assert 0 <= result['final']['test']['mIoU'] <= 1 and 'IoU_car' in result['final']['test']
    assert result['best_val']['selected_on'] == 'mIoU' and result['best_val']['test'] is not None
    assert [point['iter'] for point in result['curves']['validation']] == [2, 4]
    stamp = os.stat(osp.join(run_dir, RESULT_FILE)).st_mtime_ns

    # Session 3 finds it finished: skipped, nothing retrained or retested, counted once in the report.
    compare.main(argv)
    out = capsys.readouterr().out
    assert 'finished: 1' in out and 'finished earlier, skipped' in out
    assert os.stat(osp.join(run_dir, RESULT_FILE)).st_mtime_ns == stamp and len(_val_iters(run_dir)) == 2
    with open(osp.join(work_dir, 'results.json')) as stream:
        report = json.load(stream)
    assert [run['run'] for run in report['runs']] == ['sup-only_0.05_seed0']
    assert report['summary']['cells'][0]['mIoU']['n'] == 1
    assert osp.isfile(osp.join(work_dir, 'results.md')) and osp.isfile(osp.join(work_dir, 'curves_0.05.png'))

    # The report's tables beside the paper's ablation and of what each step adds go into every results
    # document named (the results page and the README), their prose kept; a grid of sup-only alone has no
    # step to show, so the stale steps row goes.
    documents = [tmp_path / 'results_doc.md', tmp_path / 'README.md']
    for document in documents:
        document.write_text(f'# {document.stem}\n\nProse.\n<!-- protocol-table: from the report -->\n| old |\n'
                            '<!-- /protocol-table -->\nBetween.\n<!-- protocol-steps-table: from the report -->\n'
                            '| old step |\n<!-- /protocol-steps-table -->\nMore prose.\n')
    compare.main([*argv, '--report-only', '--results-doc', *map(str, documents)])
    out = capsys.readouterr().out
    with open(osp.join(work_dir, 'results.md')) as stream:
        report_lines = stream.read().splitlines()
    for document in documents:
        assert f'{document}: its protocol-table updated' in out
        assert f'{document}: its protocol-steps-table updated' in out
        text = document.read_text()
        table = marked_table(text).splitlines()
        steps = marked_table(text, name='protocol-steps-table').splitlines()
        assert table[0].startswith('| L_sup |') and all(line in report_lines for line in table) and steps == []
        assert any(line.startswith('| x |  |  |  | sup-only |') and '(n=1)' in line for line in table)
        assert text.startswith(f'# {document.stem}\n\nProse.\n') and '\nBetween.\n' in text
        assert text.endswith('More prose.\n')

    # Another schedule in the same work dir is refused, not mixed with this run.
    message = _error([arg if arg != '4' else '6' for arg in argv])
    assert 'holds a run of another config' in message


def test_report_of_one_run_keeps_the_runs_finished_beside_it(three_way_world: str, tmp_path: Path, capsys) -> None:
    work_dir = str(tmp_path / 'protocol')
    argv = ['--methods', 'sup-only', '--ratios', '0.05', '--data-root', three_way_world, '--work-dir', work_dir, *SMOKE]
    compare.main([*argv, '--seeds', '0'])
    capsys.readouterr()

    # Training seed 1 alone rewrites the report with seed 0 in it, not without it.
    compare.main([*argv, '--seeds', '1'])
    out = capsys.readouterr().out
    assert f'the report also covers the 1 runs finished in {work_dir} outside this grid: sup-only_0.05_seed0' in out
    with open(osp.join(work_dir, 'results.json')) as stream:
        report = json.load(stream)
    assert [run['run'] for run in report['runs']] == ['sup-only_0.05_seed0', 'sup-only_0.05_seed1']
    assert report['protocol']['seeds'] == [0, 1] and report['summary']['cells'][0]['mIoU']['n'] == 2

    # Runs of another schedule are named and left out: a report never mixes two configs.
    other_schedule = [arg if arg != '4' else '6' for arg in argv]
    compare.main([*other_schedule, '--seeds', '2', '--report-only'])
    out = capsys.readouterr().out
    for run in ('sup-only_0.05_seed0', 'sup-only_0.05_seed1'):
        assert f'not in the report: {osp.join(work_dir, run)} holds a run of another config' in out
    assert 'no finished run' in out
    with open(osp.join(work_dir, 'results.json')) as stream:
        assert len(json.load(stream)['runs']) == 2


def test_started_run_of_another_precision_restarts_recorded_in_this_one(three_way_world: str, tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch,
                                                                        capsys) -> None:
    from mmengine.runner import IterBasedTrainLoop

    work_dir = str(tmp_path / 'protocol')
    argv = [
        '--methods', 'sup-only', '--ratios', '0.05', '--seeds', '0', '--data-root', three_way_world, '--work-dir',
        work_dir, *SMOKE
    ]
    record_path = osp.join(work_dir, 'sup-only_0.05_seed0', RUN_RECORD)

    def stopped_before_first_iteration(loop, data_batch) -> None:
        raise KeyboardInterrupt('stopped before iteration 1')

    # A run stopped before its first checkpoint, on a machine of the other precision: its record says so.
    monkeypatch.setattr(IterBasedTrainLoop, 'run_iter', stopped_before_first_iteration)
    with pytest.raises(KeyboardInterrupt):
        compare.main(argv)
    here = _precision_here(three_way_world, osp.dirname(record_path))
    other = 'float32' if here == 'bfloat16' else 'bfloat16'
    with open(record_path) as stream:
        record = json.load(stream)
    with open(record_path, 'w') as stream:
        json.dump(dict(record, precision=other), stream)

    # Nothing of it can be continued, so it trains from iteration 0 here, recorded in this machine's precision.
    capsys.readouterr()
    with pytest.raises(KeyboardInterrupt):
        compare.main(argv)
    assert 'stopped before its first checkpoint: training from iteration 0' in capsys.readouterr().out
    with open(record_path) as stream:
        assert json.load(stream) == dict(record, precision=here)


def test_ema_control_resumes_its_average_and_is_tested_on_it(three_way_world: str, tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """sup-only-cr-ema: stopped after iteration 2 and resumed, its average goes on from 2 updates, not from a
    copy of the resumed network; its test numbers are those of the averaged weights the checkpoint holds."""
    import torch

    from projects.SemiBEVSeg.semibevseg.experiments.protocol import evaluate_checkpoint
    work_dir = str(tmp_path / 'protocol')
    argv = [
        '--methods', 'sup-only-cr-ema', '--ratios', '0.05', '--seeds', '0', '--data-root', three_way_world,
        '--work-dir', work_dir, *SMOKE
    ]
    _stopped_after_iteration_two(argv, monkeypatch)
    compare.main(argv)

    run_dir = osp.join(work_dir, 'sup-only-cr-ema_0.05_seed0')
    with open(osp.join(run_dir, RESULT_FILE)) as stream:
        result = json.load(stream)
    assert result['resumed'] and result['evaluated'] == 'EMA' and result['best_val']['selected_on'] == 'mIoU'
    checkpoint = torch.load(osp.join(run_dir, 'iter_4.pth'), map_location='cpu', weights_only=False)
    averaged, network = checkpoint['state_dict'], checkpoint['ema_state_dict']
    assert int(network['steps']) == 4  # one update per iteration, across the resume
    assert any(  # the average is not the network
        key.endswith('weight') and not torch.equal(averaged[key], network[f'module.{key}']) for key in averaged
        if averaged[key].dtype.is_floating_point)

    # The same checkpoint tested through sup-only-cr's config (no EMA hook, so its state_dict as it is).
    plain = run_config(
        ProtocolRun(PROTOCOL_METHODS['sup-only-cr'], 0.05, 0), REPO_ROOT, str(tmp_path / 'plain'),
        _smoke_overrides(three_way_world))
    metrics = evaluate_checkpoint(plain, osp.join(run_dir, 'iter_4.pth'), str(tmp_path / 'plain'), 'plain-test')
    assert metrics['mIoU'] == result['final']['test']['mIoU']
