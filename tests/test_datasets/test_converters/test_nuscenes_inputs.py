"""Vectorised box footprints and quaternions agree with the devkit's Box and pyquaternion."""
import numpy as np
from nuscenes.utils.data_classes import Box
from pyquaternion import Quaternion

from projects.SemiBEVSeg.semibevseg.datasets.converters import box_bottom_footprints, quaternions_to_matrices


def random_boxes(count: int = 50):
    rng = np.random.default_rng(3)
    translation = rng.uniform(-500, 500, (count, 3))
    size = rng.uniform(0.3, 12, (count, 3))
    # Mostly yaw, with some pitch/roll and unnormalised quaternions, as annotations can have.
    rotation = np.stack(
        [Quaternion(axis=rng.normal(size=3) + [0, 0, 5], angle=rng.uniform(-np.pi, np.pi)).q
         for _ in range(count)]) * rng.uniform(0.9, 1.1, (count, 1))
    return translation, size, rotation


def test_footprints_equal_devkit_bottom_corners() -> None:
    translation, size, rotation = random_boxes()
    footprints = box_bottom_footprints(translation, size, rotation)
    for index in range(len(translation)):
        box = Box(translation[index], size[index], Quaternion(rotation[index]))
        np.testing.assert_allclose(footprints[index], box.bottom_corners()[:2].T, atol=1e-9)


def test_quaternion_matrices_equal_pyquaternion() -> None:
    _, _, rotation = random_boxes()
    matrices = quaternions_to_matrices(rotation)
    for quaternion, matrix in zip(rotation, matrices):
        np.testing.assert_allclose(matrix, Quaternion(quaternion).rotation_matrix, atol=1e-12)
