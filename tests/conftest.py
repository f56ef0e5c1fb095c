"""Shared pytest fixtures.

The synthetic world fixture comes first: it is the base of every data test (built once per session).
"""
import pytest

# The tiny world every data test shares: two scenes (two locations, one train and one val scene) of three
# keyframes, six cameras and the lidar each.
SYNTHETIC_TEST_WORLD = dict(num_scenes=2, samples_per_scene=3, seed=0)


@pytest.fixture(scope='session')
def synthetic_dataroot(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Path of a tiny synthetic nuScenes dataroot (``v1.0-mini`` tables, maps, images, lidar, split)."""
    from projects.SemiBEVSeg.semibevseg.datasets.synthetic import generate_synthetic_world
    root = tmp_path_factory.mktemp('synthetic-nuscenes')
    generate_synthetic_world(str(root), workers=1, version='v1.0-mini', **SYNTHETIC_TEST_WORLD)
    return str(root)
