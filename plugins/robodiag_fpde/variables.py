"""FPDE variables: end-effector coordinates first, then every joint position and velocity.

The variable order of every FPDE array (bounds, values, filter results) is
``[x, y, (z), xv, yv, (zv), q1..qn, qd1..qdn]``: the end-effector position axes, the
end-effector velocity axes, the joint positions and the joint velocities.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from robodiag.errors import ConfigError

AXES = ("x", "y", "z")


class Kinematics(Protocol):
    """What FPDE needs of a robot (the ``robodiag.robot.RobotModel`` API satisfies it)."""

    n_joints: int
    link_lengths: np.ndarray
    repeatability: np.ndarray

    def ee_position(self, q: np.ndarray, lengths: np.ndarray | None = None) -> np.ndarray: ...

    def ee_velocity(
        self, q: np.ndarray, qd: np.ndarray, lengths: np.ndarray | None = None
    ) -> np.ndarray: ...


def check_axes(axes: Any, where: str = "fpde.axes") -> tuple[str, ...]:
    """The end-effector axes as a tuple; ConfigError if empty or not among x, y, z."""
    axes = tuple(axes)
    bad = [a for a in axes if a not in AXES]
    if not axes or bad or len(set(axes)) != len(axes):
        raise ConfigError(
            f"{where}: {list(axes)} is not a list of distinct axes among {list(AXES)}; "
            "e.g. fpde.axes=[x,y]"
        )
    return axes


def axis_index(axes: tuple[str, ...]) -> list[int]:
    return [AXES.index(a) for a in axes]


def variable_names(axes: tuple[str, ...], n_joints: int) -> list[str]:
    """Names of the FPDE variables in array order."""
    return (
        list(axes)
        + [f"{a}v" for a in axes]
        + [f"q{i}" for i in range(1, n_joints + 1)]
        + [f"qd{i}" for i in range(1, n_joints + 1)]
    )


def channel_of(variable: str) -> str:
    """Recording channel of an FPDE variable (``x`` -> ``ee_x``, ``qd2`` -> ``qd_fb_2``)."""
    if variable in AXES:
        return f"ee_{variable}"
    if len(variable) == 2 and variable[1] == "v" and variable[0] in AXES:
        return f"ee_v{variable[0]}"
    if variable.startswith("qd"):
        return f"qd_fb_{variable[2:]}"
    if variable.startswith("q"):
        return f"q_fb_{variable[1:]}"
    raise ValueError(f"not an FPDE variable: {variable}")


def ee_trajectory(
    robot: Kinematics,
    q: np.ndarray,
    qd: np.ndarray,
    axes: tuple[str, ...],
    lengths: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """End-effector position and velocity along `axes`, shapes (..., len(axes)) each."""
    cols = axis_index(axes)
    pos = np.asarray(robot.ee_position(q, lengths=lengths))[..., cols]
    vel = np.asarray(robot.ee_velocity(q, qd, lengths=lengths))[..., cols]
    return pos, vel


def link_bases(
    robot: Kinematics, q: np.ndarray, qd: np.ndarray, axes: tuple[str, ...],
    velocity: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """End-effector position/velocity per metre of each link: shapes (..., n, axes).

    The tool point of a serial chain whose link offsets are scaled to `lengths` is affine in
    the lengths, so column i is FK with link i of unit length and the others of zero length,
    minus FK with all links of zero length. `velocity=False`: positions only (None).
    """
    n = robot.n_joints
    cols = axis_index(axes)
    units = np.vstack([np.zeros(n), np.eye(n)])  # all zero, then each link alone
    pos = [np.asarray(robot.ee_position(q, lengths=u))[..., cols] for u in units]
    dpos = np.stack([p - pos[0] for p in pos[1:]], axis=-2)
    if not velocity:
        return dpos, None
    vel = [np.asarray(robot.ee_velocity(q, qd, lengths=u))[..., cols] for u in units]
    return dpos, np.stack([v - vel[0] for v in vel[1:]], axis=-2)


def jacobian(
    robot: Kinematics, q: np.ndarray, axes: tuple[str, ...], step: float = 1e-6
) -> np.ndarray:
    """Positional Jacobian of the tool point by central differences: (..., axes, n)."""
    n = robot.n_joints
    cols = axis_index(axes)
    eye = np.eye(n) * step
    both = np.concatenate([q[..., None, :] + eye, q[..., None, :] - eye], axis=-2)
    pos = np.asarray(robot.ee_position(both))[..., cols]  # one FK call: (..., 2n, A)
    return np.swapaxes((pos[..., :n, :] - pos[..., n:, :]) / (2 * step), -1, -2)
