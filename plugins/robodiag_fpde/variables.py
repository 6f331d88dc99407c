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


class ChainPass:
    """One forward-kinematics pass of a serial revolute chain over joint values (..., n).

    The tool point, its velocity, its positional Jacobian and its per-link bases all come from
    the same joint frames, so a caller needing several of them computes the frames once.
    """

    def __init__(self, chain: Any, q: np.ndarray, lengths: np.ndarray | None = None) -> None:
        from robodiag.robot.kinematics import joint_frames

        self.chain = chain
        self.rots, self.poss, self.tool = joint_frames(chain, q, lengths)
        self.z = [np.einsum("...ij,j->...i", r, j.axis) for r, j in zip(self.rots, chain.joints,
                                                                        strict=True)]

    def take(self, rows: np.ndarray | tuple[np.ndarray, ...]) -> ChainPass:
        """The same pass restricted to `rows` of the leading axis (no new frames)."""
        out = object.__new__(ChainPass)
        out.chain = self.chain
        out.rots = [r[rows] for r in self.rots]
        out.poss = [p[rows] for p in self.poss]
        out.tool, out.z = self.tool[rows], [z[rows] for z in self.z]
        return out

    def velocity(self, qd: np.ndarray) -> np.ndarray:
        """Tool-point velocity (..., 3), the sum of ``z_i x (tool - p_i) qd_i``."""
        qd = np.asarray(qd, dtype=float)
        vel = np.zeros(self.tool.shape)
        for i, z in enumerate(self.z):
            vel = vel + np.cross(z, self.tool - self.poss[i]) * qd[..., i : i + 1]
        return vel

    def jacobian(self) -> np.ndarray:
        """Positional Jacobian (..., 3, n): column i is ``z_i x (tool - p_i)``."""
        return np.stack([np.cross(z, self.tool - p) for z, p in zip(self.z, self.poss,
                                                                    strict=True)], axis=-1)

    def bases(self, qd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Tool-point position and velocity per metre of each link: (..., n, 3) each.

        Link i's offset turns with frame i, d_i = R_i û_i; its velocity term is ω_i x d_i with
        ω_i = Σ_{j <= i} qd_j z_j (the tool point is affine in the link lengths). Velocity None
        without `qd`.
        """
        offsets = [j.offset for j in self.chain.joints[1:]] + [self.chain.tool]
        units = [o / np.linalg.norm(o) if np.linalg.norm(o) > 0 else 0.0 * o for o in offsets]
        d = [np.einsum("...ij,j->...i", r, u) for r, u in zip(self.rots, units, strict=True)]
        dpos = np.stack(d, axis=-2)
        if qd is None:
            return dpos, None
        qd = np.asarray(qd, dtype=float)
        omega = np.zeros(self.tool.shape)
        dvel = []
        for i, z in enumerate(self.z):
            omega = omega + z * qd[..., i : i + 1]
            dvel.append(np.cross(omega, d[i]))
        return dpos, np.stack(dvel, axis=-2)


def chain_pass(robot: Kinematics, q: np.ndarray,
               lengths: np.ndarray | None = None) -> ChainPass | None:
    """A `ChainPass` of `robot` (a RobotModel's revolute chain); None for other robots, which
    are asked through the `Kinematics` methods instead."""
    chain = getattr(robot, "chain", None)
    if chain is None or not hasattr(chain, "joints") or not hasattr(chain, "tool"):
        return None
    return ChainPass(chain, q, lengths)


def ee_trajectory(
    robot: Kinematics,
    q: np.ndarray,
    qd: np.ndarray,
    axes: tuple[str, ...],
    lengths: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """End-effector position and velocity along `axes`, shapes (..., len(axes)) each."""
    cols = axis_index(axes)
    fk = chain_pass(robot, q, lengths)
    if fk is not None:  # one pass of the frames for both
        return fk.tool[..., cols], fk.velocity(qd)[..., cols]
    pos = np.asarray(robot.ee_position(q, lengths=lengths))[..., cols]
    vel = np.asarray(robot.ee_velocity(q, qd, lengths=lengths))[..., cols]
    return pos, vel


def trajectory_and_bases(
    robot: Kinematics, q: np.ndarray, qd: np.ndarray, axes: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`ee_trajectory` and `link_bases` of the same joint values, from one pass of the frames."""
    cols = axis_index(axes)
    fk = chain_pass(robot, q)
    if fk is None:
        bpos, bvel = link_bases(robot, q, qd, axes)
        assert bvel is not None  # link_bases with its velocity
        return (*ee_trajectory(robot, q, qd, axes), bpos, bvel)
    dpos, dvel = fk.bases(qd)
    assert dvel is not None  # bases() with qd gives the velocity term
    return fk.tool[..., cols], fk.velocity(qd)[..., cols], dpos[..., cols], dvel[..., cols]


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
    fk = chain_pass(robot, q)
    if fk is not None:  # from one pass of the frames
        dpos, dvel = fk.bases(qd if velocity else None)
        return dpos[..., cols], None if dvel is None else dvel[..., cols]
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
    """Positional Jacobian of the tool point: (..., axes, n).

    Of a RobotModel's revolute chain from its frames (``z_i x (tool - p_i)``); of another
    robot by central differences of its ``ee_position``.
    """
    n = robot.n_joints
    cols = axis_index(axes)
    fk = chain_pass(robot, q)
    if fk is not None:
        return fk.jacobian()[..., cols, :]
    eye = np.eye(n) * step
    both = np.concatenate([q[..., None, :] + eye, q[..., None, :] - eye], axis=-2)
    pos = np.asarray(robot.ee_position(both))[..., cols]  # one FK call: (..., 2n, A)
    return np.swapaxes((pos[..., :n, :] - pos[..., n:, :]) / (2 * step), -1, -2)
