"""The results document's protocol table: rewritten from the report between its markers, the prose kept."""
import os
from pathlib import Path

import pytest

from projects.SemiBEVSeg.semibevseg.experiments import (ProtocolError, check_results_document, marked_table,
                                                        write_results_document_table)

DOCUMENT = ('# Results\n\nBefore the table.\n\n<!-- protocol-table: from results.json -->\n| a | b |\n| 1 | 2 |\n'
            '<!-- /protocol-table -->\n\nAfter the table: | not a row of it |\n')


def test_only_the_marked_rows_change(tmp_path: Path) -> None:
    path = tmp_path / 'results.md'
    path.write_text(DOCUMENT)
    report = ['## A heading of the report', '', '| a | b |', '| :---: | ---: |', '| 3 | 4 |', '', 'a note']
    assert write_results_document_table(str(path), report)
    assert path.read_text() == DOCUMENT.replace('| 1 | 2 |\n', '| :---: | ---: |\n| 3 | 4 |\n')
    assert marked_table(path.read_text()).splitlines() == ['| a | b |', '| :---: | ---: |', '| 3 | 4 |']


def test_an_unchanged_table_leaves_the_file_untouched(tmp_path: Path) -> None:
    path = tmp_path / 'results.md'
    path.write_text(DOCUMENT)
    os.utime(path, ns=(1, 1))
    assert not write_results_document_table(str(path), ['| a | b |', '| 1 | 2 |'])
    assert path.read_text() == DOCUMENT and os.stat(path).st_mtime_ns == 1


@pytest.mark.parametrize('text, found', [('# No table\n', 0), (DOCUMENT + DOCUMENT, 2),
                                         (DOCUMENT.replace('<!-- /protocol-table -->', ''), 0)])
def test_a_document_without_exactly_one_table_is_named_and_kept(tmp_path: Path, text: str, found: int) -> None:
    path = tmp_path / 'results.md'
    path.write_text(text)
    with pytest.raises(ProtocolError, match=f'{path} must hold exactly one table .* found {found}'):
        check_results_document(str(path))
    with pytest.raises(ProtocolError, match=str(path)):
        write_results_document_table(str(path), ['| a |'])
    assert path.read_text() == text


def test_a_missing_document_is_named(tmp_path: Path) -> None:
    with pytest.raises(ProtocolError, match=f'--results-doc {tmp_path / "absent.md"}: no such file'):
        check_results_document(str(tmp_path / 'absent.md'))


def test_each_named_table_is_written_into_its_own_block(tmp_path: Path) -> None:
    path = tmp_path / 'results.md'
    path.write_text(DOCUMENT + '\n<!-- protocol-steps-table: from results.json -->\n<!-- /protocol-steps-table -->\n')
    check_results_document(str(path))
    assert write_results_document_table(str(path), ['| step |', '| 5 |'], 'protocol-steps-table')
    assert marked_table(path.read_text(), name='protocol-steps-table') == '| step |\n| 5 |\n'
    assert marked_table(path.read_text()) == '| a | b |\n| 1 | 2 |\n'


def test_a_document_without_the_steps_table_is_refused_naming_it(tmp_path: Path) -> None:
    path = tmp_path / 'results.md'
    path.write_text(DOCUMENT)
    with pytest.raises(ProtocolError, match='"<!-- protocol-steps-table: ... -->" .* found 0'):
        check_results_document(str(path))
