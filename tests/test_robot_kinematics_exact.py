"""The kinematics' fast forms are numpy's plain ones bit for bit (the twin's recordings rest
on it): einsum, the stacked matrix product, Rodrigues' formula, np.cross."""

from __future__ import annotations

import numpy as np
import pytest

from robodiag.robot import kinematics


def stack(seed: int, shape: tuple[int, ...]) -> np.ndarray:
    """Random values with exact and negative zeros mixed in."""
    rng = np.random.default_rng(seed)
    out = rng.standard_normal(shape)
    out[rng.random(shape) < 0.15] = 0.0
    out[rng.random(shape) < 0.1] *= -0.0
    return out


@pytest.mark.parametrize("vector", [[0.0125, 0.0, 0.074], [0.0, 0.0, 1.0], [0.0, -0.0, 0.0],
                                    [0.3, -0.2, 0.1], [-1.0, 0.0, 0.0]])
def test_rotate_is_einsum(vector: list[float]) -> None:
    rot, v = stack(0, (500, 3, 3)), np.array(vector)
    expected = np.einsum("...ij,j->...i", rot, v)
    assert kinematics._rotate(rot, v, True).tobytes() == expected.tobytes()
    rot[3, 1, 1] = np.nan  # not finite: einsum itself
    assert np.array_equal(kinematics._rotate(rot, v, False), np.einsum("...ij,j->...i", rot, v),
                          equal_nan=True)


def test_times_is_the_stacked_matrix_product() -> None:
    rows, matrix = stack(1, (400, 3, 3)), stack(2, (3, 3))
    assert kinematics._times(rows, matrix).tobytes() == (rows @ matrix).tobytes()
    transposed = np.swapaxes(rows, -1, -2)
    assert (rows @ np.ascontiguousarray(transposed)).tobytes() == (rows @ transposed).tobytes()


@pytest.mark.parametrize("axis", [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0],
                                  [0.6, 0.0, 0.8], [0.48, 0.6, 0.64]])
def test_axis_rotation_is_rodrigues_formula(axis: list[float]) -> None:
    angle = stack(3, (300,)) * 4.0
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    expected = np.eye(3) + s * k + (1.0 - c) * (k @ k)
    assert kinematics.axis_rotation(np.array(axis), angle).tobytes() == expected.tobytes()
    angle[7] = np.inf  # not finite: every entry computed, NaN where the formula gives it
    with np.errstate(invalid="ignore"):
        expected = np.eye(3) + np.sin(angle)[:, None, None] * k + (
            1.0 - np.cos(angle)[:, None, None]) * (k @ k)
        assert np.array_equal(kinematics.axis_rotation(np.array(axis), angle), expected,
                              equal_nan=True)


def test_cross_is_numpy_cross() -> None:
    a, b = stack(4, (200, 3)), stack(5, (200, 3))
    assert kinematics._cross(a, b).tobytes() == np.cross(a, b).tobytes()
    assert kinematics._cross(a[0], b).tobytes() == np.cross(a[0], b).tobytes()
