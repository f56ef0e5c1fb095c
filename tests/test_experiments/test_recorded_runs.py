"""The committed protocol results stay the results of the configs at this commit.

A change of a protocol config (or of a base it inherits) that alters what the Runner builds would make every
recorded run of it the result of a config that no longer exists; ``compare.py`` would refuse to resume or skip
those runs, and the report would mix two protocols. This test fails on such a change, naming the run.
"""
import glob
import json
import os.path as osp
import sys
from typing import List

import pytest

from projects.SemiBEVSeg.semibevseg.experiments import RunOverrides, build_grid, config_fingerprint, run_config

sys.path.insert(0, osp.abspath(osp.join(osp.dirname(__file__), '..', '..', 'tools', 'experiments')))
import compare  # noqa: E402

PROTOCOL_RESULTS = osp.join(compare.REPO_ROOT, 'results', 'protocol')


def recorded_runs() -> List[str]:
    return sorted(glob.glob(osp.join(PROTOCOL_RESULTS, '*', 'protocol_run.json')))


def test_the_repository_records_protocol_runs() -> None:
    assert recorded_runs(), f'no protocol_run.json under {PROTOCOL_RESULTS}'


@pytest.mark.parametrize('record_path', recorded_runs(), ids=lambda path: osp.basename(osp.dirname(path)))
def test_a_recorded_run_is_the_run_its_config_builds_today(record_path: str) -> None:
    with open(record_path) as stream:
        record = json.load(stream)
    (run, ) = build_grid([record['method']], [record['ratio']], [record['seed']], compare.REPO_ROOT)
    assert run.name == record['run'] == osp.basename(osp.dirname(record_path))
    assert run.method.config_path(run.ratio, '') == record['config']
    # As compare.py builds it on its default world (the fingerprint counts the data root).
    cfg = run_config(run, compare.REPO_ROOT, osp.join('results', 'protocol', run.name),
                     RunOverrides(data_root=compare.DEFAULT_DATA_ROOT))
    assert config_fingerprint(cfg) == record['fingerprint'], (
        f'{record["config"]} no longer builds the run recorded in {record_path}: rerun it under a new work dir, '
        'or restore the config')
