"""docs/results.md: every config it names exists, every paper number it quotes is marked as the paper's, and
its protocol tables, and the README's copy of them, are the committed protocol results'."""
import json
import re
from pathlib import Path
from typing import Callable

import pytest

from projects.SemiBEVSeg.semibevseg.experiments import (BASELINE_METHOD, DEFAULT_METHODS, DEFAULT_RATIOS,
                                                        PROTOCOL_METHODS, control_table, marked_table,
                                                        paper_ablation_table, summarize)
from projects.SemiBEVSeg.semibevseg.experiments.paper_reference import COMPONENTS, PAPER_COMPONENT_ABLATION
from projects.SemiBEVSeg.semibevseg.structures import BEV_CLASSES

REPO_ROOT = Path(__file__).resolve().parents[2]
RESULTS = REPO_ROOT / 'docs' / 'results.md'


def test_every_config_named_in_the_results_page_exists() -> None:
    text = RESULTS.read_text()
    names = re.findall(r'`([^`\s]+\.py)`', text)
    assert len(names) > 60
    missing = []
    for name in names:
        if name.startswith(('tools/', 'projects/')):
            continue
        candidates = [
            REPO_ROOT / name, REPO_ROOT / 'configs' / name, REPO_ROOT / 'configs' / 'semibevseg' / 'ablations' / name,
            REPO_ROOT / 'configs' / '_base_' / 'schedules' / Path(name).name
        ]
        if not any(path.is_file() for path in candidates):
            missing.append(name)
    assert not missing, f'docs/results.md names configs that do not exist: {missing}'


def test_paper_tables_are_filled_and_marked() -> None:
    text = RESULTS.read_text()
    assert 'could not be read' not in text and 'not reported here' not in text
    paper_rows = [line for line in text.splitlines() if line.startswith('|') and '(paper)' in line]
    # mIoU of 6 methods, 24 per-class rows, 3D-to-2D (2), components (6), border (3), augmentation (5),
    # perturbation (3).
    assert len(paper_rows) >= 6 + 24 + 2 + 6 + 3 + 5 + 3
    assert '| 10 % | Semi-BEVseg (paper) | 20.1 | 60.8 |' in text
    assert '| x |  |  | x |' in text and '17.5 / 19.2 / 21.1 / 22.8 (paper)' in text


def test_components_table_quotes_the_paper_reference_data() -> None:
    """The Components table's paper column is the data the protocol report uses, row by row."""
    text = RESULTS.read_text()
    section = text.split('### Components', 1)[1].split('\n### ', 1)[0]
    quoted = {}
    for line in section.splitlines():
        cells = [cell.strip() for cell in line.strip('|').split('|')]
        if len(cells) != len(COMPONENTS) + 5 or not cells[-1].endswith('(paper)'):
            continue
        components = tuple(name for name, mark in zip(COMPONENTS, cells) if mark == 'x')
        numbers = [float(value) for value in cells[-1].removesuffix('(paper)').split('/')]
        quoted[components] = dict(zip((0.05, 0.1, 0.2, 0.4), numbers))
    assert quoted == PAPER_COMPONENT_ABLATION


@pytest.mark.parametrize('document', ['docs/results.md', 'README.md'])
@pytest.mark.parametrize('name, table', [('protocol-table', paper_ablation_table),
                                         ('protocol-steps-table', control_table)])
def test_protocol_tables_are_the_committed_results(document: str, name: str, table: Callable) -> None:
    block = marked_table((REPO_ROOT / document).read_text(), document, name)
    with open(REPO_ROOT / 'results' / 'protocol' / 'results.json') as stream:
        runs = json.load(stream)['runs']
    methods = [PROTOCOL_METHODS[method] for method in DEFAULT_METHODS]
    summary = summarize(runs, BEV_CLASSES, BASELINE_METHOD, methods)
    expected = [line for line in table(summary, methods, DEFAULT_RATIOS) if line.startswith('|')]
    assert expected and block.splitlines() == expected, (
        f'the {name} of {document} is not that of results/protocol/results.json: write it with '
        '`python tools/experiments/compare.py --work-dir results/protocol --report-only --ratios 0.05 0.1 '
        '--results-doc docs/results.md README.md`')
