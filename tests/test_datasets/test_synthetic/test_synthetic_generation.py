"""Generation is deterministic per seed (any number of workers), atomic, and refuses bad arguments."""
import os
import threading
from pathlib import Path
from typing import Dict

import pytest
from killed_writer import kill_during_write

from projects.SemiBEVSeg.semibevseg.datasets.synthetic import generate_synthetic_world, writer


def _files(root: Path) -> Dict[str, bytes]:
    return {str(path.relative_to(root)): path.read_bytes() for path in sorted(root.rglob('*')) if path.is_file()}


def test_same_arguments_give_byte_identical_worlds_with_any_worker_count(tmp_path: Path) -> None:
    arguments = dict(num_scenes=1, samples_per_scene=2, seed=3)
    summary = generate_synthetic_world(str(tmp_path / 'a'), workers=1, **arguments)
    generate_synthetic_world(str(tmp_path / 'b'), workers=2, **arguments)
    first, second = _files(tmp_path / 'a'), _files(tmp_path / 'b')
    assert sorted(first) == sorted(second)
    assert [name for name in first if first[name] != second[name]] == []
    # 13 tables, 2 x (6 images + 1 sweep), 1 semantic prior, 1 map expansion, the split; nothing temporary.
    assert len(first) == 13 + 14 + 3
    assert not [name for name in first if '.tmp-' in name or '.old-' in name]
    assert summary['counts']['sample'] == 2 and summary['counts']['sample_data'] == 14
    assert summary['split'] == dict(train=1, val=0)

    # A process with other threads must not fork its workers (an inherited lock can hang them): the
    # workers then come from a fork server, with the same result.
    release = threading.Event()
    helper = threading.Thread(target=release.wait)
    helper.start()
    try:
        generate_synthetic_world(str(tmp_path / 'd'), workers=2, **arguments)
    finally:
        release.set()
        helper.join()
    assert _files(tmp_path / 'd') == first

    generate_synthetic_world(str(tmp_path / 'c'), workers=1, num_scenes=1, samples_per_scene=2, seed=4)
    other = _files(tmp_path / 'c')
    images = [first[name] for name in sorted(first) if name.endswith('.jpg')]
    other_images = [other[name] for name in sorted(other) if name.endswith('.jpg')]
    assert len(images) == len(other_images) == 12
    assert all(image != other_image for image, other_image in zip(images, other_images))


@pytest.mark.parametrize('arguments, message', [
    (dict(num_scenes=0), 'num_scenes'),
    (dict(samples_per_scene=1), 'samples_per_scene'),
    (dict(workers=0), 'workers'),
    (dict(version='../v1.0-mini'), 'version'),
])
def test_bad_arguments_are_refused_before_anything_is_written(tmp_path: Path, arguments: dict, message: str) -> None:
    defaults = dict(num_scenes=1, samples_per_scene=2, seed=0)
    with pytest.raises(ValueError, match=message):
        generate_synthetic_world(str(tmp_path / 'world'), **{**defaults, **arguments})
    assert not os.path.exists(tmp_path / 'world')


def test_the_next_run_removes_what_a_killed_write_left_behind(tmp_path: Path) -> None:
    target = tmp_path / 'samples' / 'CAM_FRONT' / 'image.jpg'
    target.parent.mkdir(parents=True)
    kill_during_write(target)
    assert not target.exists() and len(list(target.parent.iterdir())) == 1
    staging = tmp_path / 'v1.0-mini.tmp-123'  # an interrupted write_tables
    staging.mkdir()
    assert writer.remove_temporaries(str(tmp_path)) == 2
    assert list(target.parent.iterdir()) == [] and not staging.exists()
