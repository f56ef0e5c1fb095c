"""semibevseg: install_requires and extras_require come from requirements/*.txt (as in OpenMMLab projects).

tools/setup_env.sh installs torch and a compiled mmcv first and then this package with ``--no-deps``; a plain
``pip install -e .[tests]`` on a machine that already has torch and mmcv 2.1.0 (with ops) works too.
"""
import os.path as osp
from setuptools import find_packages, setup
from typing import List

ROOT = osp.dirname(osp.abspath(__file__))


def parse_requirements(name: str) -> List[str]:
    """Requirement lines of ``requirements/<name>.txt`` (comments and blank lines dropped, markers kept)."""
    requirements = []
    with open(osp.join(ROOT, 'requirements', f'{name}.txt')) as handle:
        for line in handle:
            line = line.split('#', 1)[0].strip()
            if line and not line.startswith('-'):
                requirements.append(line)
    return requirements


setup(
    name='semibevseg',
    version='0.1.0',
    description='Semi-supervised monocular BEV semantic segmentation on nuScenes (OpenMMLab plugin)',
    packages=find_packages(include=['projects', 'projects.*']),
    # PON's scene split and the fused GroupNorm's C++ source (compiled on first use) ship with the package, so
    # non-editable installs find them too.
    package_data={
        'projects.SemiBEVSeg.semibevseg.datasets': ['splits/*.json'],
        'projects.SemiBEVSeg.semibevseg.models.layers': ['csrc/*.cpp'],
    },
    python_requires='>=3.10',
    install_requires=parse_requirements('runtime'),
    extras_require={
        'tests': parse_requirements('tests'),
        'build': parse_requirements('build'),
        'mim': parse_requirements('mminstall'),
        'lint': parse_requirements('lint'),
        'all': parse_requirements('runtime') + parse_requirements('tests'),
    },
)
