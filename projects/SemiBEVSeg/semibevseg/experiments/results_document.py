"""Keep a table of a hand-written Markdown document (``docs/results.md``) equal to the protocol's report.

The document marks the table with an opening comment ``<!-- protocol-table: ... -->`` (the text after the
colon says where the table comes from) and a closing ``<!-- /protocol-table -->``; only the lines between
them are rewritten, so the prose around the table stays the author's.
"""
import os.path as osp
import re
from typing import Sequence

from ..fileio import write_text_atomic
from .protocol import ProtocolError

TABLE_BLOCK = re.compile(r'(<!-- protocol-table:[^>]*-->\n)(.*?)(<!-- /protocol-table -->)', re.S)


def marked_table(text: str, path: str = 'the document') -> str:
    """The lines between the protocol-table markers of ``text``.

    Args:
        text: Markdown text.
        path: Where ``text`` comes from, for the error message.

    Raises:
        ProtocolError: ``text`` has no marked block, or more than one.
    """
    blocks = TABLE_BLOCK.findall(text)
    if len(blocks) != 1:
        raise ProtocolError(f'{path} must hold exactly one table between "<!-- protocol-table: ... -->" and '
                            f'"<!-- /protocol-table -->" lines, found {len(blocks)}')
    return blocks[0][1]


def check_results_document(path: str) -> None:
    """Fail before any training when ``path`` cannot take the table (missing file, markers absent or repeated)."""
    if not osp.isfile(path):
        raise ProtocolError(f'--results-doc {path}: no such file (expected a Markdown document with a '
                            '"<!-- protocol-table: ... -->" block, e.g. docs/results.md)')
    with open(path, encoding='utf-8') as stream:
        marked_table(stream.read(), path)


def write_results_document_table(path: str, lines: Sequence[str]) -> bool:
    """Replace the marked table of the Markdown document ``path`` by the table rows of ``lines``.

    Args:
        path: Markdown document with one protocol-table block.
        lines: Markdown lines (``paper_ablation_table``'s); only the table rows (starting with '|') are written,
            the section heading and notes that come with them belong to the report, not to the document.

    Returns:
        Whether the document changed. It is written atomically, and not at all when its table is already
        ``lines``' (the file keeps its time stamp).
    """
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    marked_table(text, path)
    rows = ''.join(f'{line}\n' for line in lines if line.startswith('|'))
    updated = TABLE_BLOCK.sub(lambda match: match.group(1) + rows + match.group(3), text)
    if updated == text:
        return False
    write_text_atomic(path, updated)
    return True
