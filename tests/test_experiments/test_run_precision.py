"""The precision a protocol run trains in here, and the one a recorded run trained in."""
import json
import os
from pathlib import Path

from mmengine.config import Config

from projects.SemiBEVSeg.semibevseg.engine.mixed_precision_optim_wrapper import cpu_bfloat16_support
from projects.SemiBEVSeg.semibevseg.experiments import recorded_precision, training_precision


def _config(**optim_wrapper) -> Config:
    return Config(dict(optim_wrapper=dict(optimizer=dict(type='Adam', lr=1e-3), **optim_wrapper)))


def test_auto_resolves_to_what_this_cpu_runs() -> None:
    precision, reason = training_precision(_config(type='MixedPrecisionOptimWrapper', dtype='auto'), 'cpu')
    assert precision == ('bfloat16' if cpu_bfloat16_support()[0] else 'float32'), reason


def test_float32_and_plain_wrappers_train_in_float32() -> None:
    assert training_precision(_config(type='MixedPrecisionOptimWrapper', dtype='float32'), 'cpu')[0] == 'float32'
    assert training_precision(_config(type='OptimWrapper'), 'cpu')[0] == 'float32'
    assert training_precision(_config(type='AmpOptimWrapper', dtype='bfloat16'), 'cuda')[0] == 'bfloat16'


def _log(work_dir: Path, line: str) -> None:
    session = work_dir / '20261215_165436'
    os.makedirs(session)
    (session / '20261215_165436.log').write_text(f'2026/12/15 16:54:37 - mmengine - INFO - Config: ...\n{line}\n')


def test_a_run_recorded_before_the_field_reads_its_training_log(tmp_path: Path) -> None:
    _log(
        tmp_path, '2026/12/15 16:54:38 - mmengine - INFO - MixedPrecisionOptimWrapper: training in bfloat16 '
        'autocast on the CPU (AMX / AVX512-BF16)')
    assert recorded_precision(str(tmp_path), dict(fingerprint='f' * 64)) == 'bfloat16'
    # The record's own field wins over the log.
    record = dict(fingerprint='f' * 64, precision='float32')
    (tmp_path / 'protocol_run.json').write_text(json.dumps(record))
    assert recorded_precision(str(tmp_path), record) == 'float32'
    assert recorded_precision(str(tmp_path)) == 'float32'  # read from protocol_run.json


def test_a_run_without_record_field_or_log_line_is_unknown(tmp_path: Path) -> None:
    _log(tmp_path, '2026/12/15 16:54:38 - mmengine - INFO - Checkpoints will be saved to ...')
    assert recorded_precision(str(tmp_path)) is None
