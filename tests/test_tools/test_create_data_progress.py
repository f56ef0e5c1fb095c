"""tools/create_data.py synthetic shows its progress while it renders; --no-progress keeps logs clean."""
import os.path as osp
import sys

REPO_ROOT = osp.abspath(osp.join(osp.dirname(__file__), '..', '..'))
sys.path.insert(0, osp.join(REPO_ROOT, 'tools'))
import create_data  # noqa: E402

WORLD = ['--scenes', '2', '--samples-per-scene', '2', '--seed', '3']


def test_synthetic_world_reports_each_rendered_keyframe(tmp_path, capfd) -> None:
    create_data.main(['synthetic', '--out-dir', str(tmp_path / 'world'), *WORLD])
    captured = capfd.readouterr()
    assert 'synthetic world' in captured.err and '4/4' in captured.err  # 2 scenes x 2 keyframes
    assert '"dataroot"' in captured.out  # the summary still goes to stdout


def test_no_progress_prints_only_the_summary(tmp_path, capfd) -> None:
    create_data.main(['synthetic', '--out-dir', str(tmp_path / 'world'), *WORLD, '--no-progress'])
    captured = capfd.readouterr()
    assert 'synthetic world' not in captured.err and 'keyframe' not in captured.err
    assert osp.isfile(tmp_path / 'world' / 'semibevseg_split.json')
