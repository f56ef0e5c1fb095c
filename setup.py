from setuptools import find_packages, setup

setup(
    name='semibevseg',
    version='0.1.0',
    description='Semi-supervised monocular BEV semantic segmentation on nuScenes (OpenMMLab plugin)',
    packages=find_packages(include=['projects', 'projects.*']),
    # PON's scene split ships with the package, so non-editable installs find it too.
    package_data={'projects.SemiBEVSeg.semibevseg.datasets': ['splits/*.json']},
    python_requires='>=3.10',
)
