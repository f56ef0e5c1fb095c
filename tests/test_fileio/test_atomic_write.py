"""fileio.atomic_write: every kind of content lands complete or not at all, a full disk is named, and a killed
writer leaves only a temporary file that TEMPORARY_NAME recognises."""
import json
import os
import pickle
from pathlib import Path

import cv2
import numpy as np
import pytest
from killed_writer import kill_during_write
from matplotlib.figure import Figure
from simulated_full_disk import SimulatedFullDisk

from projects.SemiBEVSeg.semibevseg.fileio import (TEMPORARY_NAME, DiskFullError, open_atomic, write_bytes_atomic,
                                                   write_figure_atomic, write_image_atomic, write_json_atomic,
                                                   write_text_atomic)


def test_each_kind_of_content_reads_back(tmp_path: Path) -> None:
    write_bytes_atomic(str(tmp_path / 'a' / 'b.bin'), b'\x00\x01')  # the folder is created
    write_text_atomic(str(tmp_path / 'c.txt'), 'grüße')
    write_json_atomic(str(tmp_path / 'd.json'), dict(b=1, a=[2]), indent=2)
    bgr = np.zeros((4, 6, 3), np.uint8)
    bgr[..., 0] = 255
    write_image_atomic(str(tmp_path / 'blue_bgr.png'), bgr)
    write_image_atomic(str(tmp_path / 'red_rgb.png'), bgr, rgb=True)
    figure = Figure(figsize=(1, 1), dpi=20)
    figure.add_subplot(1, 1, 1).plot([0, 1], [1, 0])
    write_figure_atomic(str(tmp_path / 'plot.png'), figure)
    with open_atomic(str(tmp_path / 'e.pkl')) as stream:
        pickle.dump(dict(x=np.arange(3)), stream)

    assert (tmp_path / 'a' / 'b.bin').read_bytes() == b'\x00\x01'
    assert (tmp_path / 'c.txt').read_text(encoding='utf-8') == 'grüße'
    assert (tmp_path / 'd.json').read_text() == json.dumps(dict(b=1, a=[2]), indent=2) + '\n'
    assert cv2.imread(str(tmp_path / 'blue_bgr.png'))[0, 0].tolist() == [255, 0, 0]
    assert cv2.imread(str(tmp_path / 'red_rgb.png'))[0, 0].tolist() == [0, 0, 255]
    assert cv2.imread(str(tmp_path / 'plot.png')).shape == (20, 20, 3)
    assert pickle.loads((tmp_path / 'e.pkl').read_bytes())['x'].tolist() == [0, 1, 2]
    assert not [path for path in tmp_path.rglob('*') if TEMPORARY_NAME.search(path.name)]


def test_a_failure_while_streaming_keeps_the_previous_file(tmp_path: Path) -> None:
    path = tmp_path / 'predictions.pkl'
    path.write_bytes(b'previous')
    with pytest.raises(KeyboardInterrupt):
        with open_atomic(str(path)) as stream:
            stream.write(b'half of the new ')
            raise KeyboardInterrupt
    assert path.read_bytes() == b'previous' and os.listdir(tmp_path) == ['predictions.pkl']


def test_an_image_that_cannot_be_encoded_writes_nothing(tmp_path: Path) -> None:
    with pytest.raises(OSError, match='could not encode .*panel.xyz'):
        write_image_atomic(str(tmp_path / 'panel.xyz'), np.zeros((4, 4, 3), np.uint8))
    assert os.listdir(tmp_path) == []


def test_a_full_disk_names_the_file_and_what_it_needs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / 'metrics.json'
    path.write_text('{}\n')
    SimulatedFullDisk(str(tmp_path), capacity=10).install(monkeypatch)
    with pytest.raises(DiskFullError, match='metrics.json: it needs 101 bytes') as error:
        write_json_atomic(str(path), 'x' * 98)
    assert error.value.needed == 101 and error.value.free == 0
    # A stream's final size is unknown: the message gives the bytes it had produced as a lower bound.
    with pytest.raises(DiskFullError, match='stream.bin: it needs at least 30 bytes'):
        with open_atomic(str(tmp_path / 'stream.bin')) as stream:
            stream.write(b'x' * 30)
    assert path.read_text() == '{}\n' and os.listdir(tmp_path) == ['metrics.json']


def test_a_killed_writer_leaves_the_previous_file_and_a_recognisable_temporary(tmp_path: Path) -> None:
    path = tmp_path / 'info.json'
    path.write_bytes(b'previous')
    kill_during_write(path)
    leftovers = sorted(name for name in os.listdir(tmp_path) if name != 'info.json')
    assert path.read_bytes() == b'previous'
    assert len(leftovers) == 1 and leftovers[0].startswith('info.json.') and TEMPORARY_NAME.search(leftovers[0])
    assert (tmp_path / leftovers[0]).read_bytes() == b'new content'
    assert not TEMPORARY_NAME.search('info.json') and not TEMPORARY_NAME.search('notes.tmp')


def test_print_json_report_prints_and_writes_the_same_document(tmp_path, capsys) -> None:
    from projects.SemiBEVSeg.semibevseg.fileio import print_json_report
    document = dict(config='c.py', figures=dict(mean=1.5, runs=[1, 2]))
    print_json_report(document, str(tmp_path / 'out.json'))
    printed = capsys.readouterr().out
    assert json.loads(printed) == document
    assert (tmp_path / 'out.json').read_text() == printed
    print_json_report(document)
    assert json.loads(capsys.readouterr().out) == document
