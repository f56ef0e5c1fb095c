"""Keep tables of a hand-written Markdown document (``docs/results.md``) equal to the protocol's report.

The document marks each table with an opening comment ``<!-- NAME: ... -->`` (the text after the colon says
where the table comes from) and a closing ``<!-- /NAME -->``, NAME one of ``DOCUMENT_TABLES``; only the lines
between them are rewritten, so the prose around the tables stays the author's.
"""
import os.path as osp
import re
from typing import Sequence

from ..fileio import write_text_atomic
from .protocol import ProtocolError

# The report's tables a results document carries, marker name -> key of ``write_protocol_outputs``' return:
# beside the paper's ablation, and what each step adds.
DOCUMENT_TABLES = {'protocol-table': 'paper_table', 'protocol-steps-table': 'steps_table'}


def _table_block(name: str) -> re.Pattern[str]:
    return re.compile(rf'(<!-- {re.escape(name)}:[^>]*-->\n)(.*?)(<!-- /{re.escape(name)} -->)', re.S)


def marked_table(text: str, path: str = 'the document', name: str = 'protocol-table') -> str:
    """The lines between the ``name`` markers of ``text``.

    Args:
        text: Markdown text.
        path: Where ``text`` comes from, for the error message.
        name: The table's marker name (``DOCUMENT_TABLES``).

    Raises:
        ProtocolError: ``text`` has no block of that name, or more than one.
    """
    blocks = _table_block(name).findall(text)
    if len(blocks) != 1:
        raise ProtocolError(f'{path} must hold exactly one table between "<!-- {name}: ... -->" and '
                            f'"<!-- /{name} -->" lines, found {len(blocks)}')
    return blocks[0][1]


def check_results_document(path: str) -> None:
    """Fail before any training when ``path`` cannot take the tables (missing file, markers absent or
    repeated)."""
    if not osp.isfile(path):
        raise ProtocolError(f'--results-doc {path}: no such file (expected a Markdown document with a block '
                            f'of each of {", ".join(DOCUMENT_TABLES)}, "<!-- NAME: ... -->" to "<!-- /NAME -->", '
                            'e.g. docs/results.md)')
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    for name in DOCUMENT_TABLES:
        marked_table(text, path, name)


def write_results_document_table(path: str, lines: Sequence[str], name: str = 'protocol-table') -> bool:
    """Replace the ``name`` table of the Markdown document ``path`` by the table rows of ``lines``.

    Args:
        path: Markdown document with one block of that name.
        lines: Markdown lines (``paper_ablation_table``'s or ``control_table``'s); only the table rows
            (starting with '|') are written, the section heading and notes that come with them belong to the
            report, not to the document.
        name: The table's marker name (``DOCUMENT_TABLES``).

    Returns:
        Whether the document changed. It is written atomically, and not at all when its table is already
        ``lines``' (the file keeps its time stamp).
    """
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    marked_table(text, path, name)
    rows = ''.join(f'{line}\n' for line in lines if line.startswith('|'))
    updated = _table_block(name).sub(lambda match: match.group(1) + rows + match.group(3), text)
    if updated == text:
        return False
    write_text_atomic(path, updated)
    return True
