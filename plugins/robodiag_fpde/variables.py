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
    the same joint frames, so a caller needing several of them computes the frames once. The
    samples are kept on the last axis (every array (..., S), contiguous): per joint, one matrix
    product of the previous frame with the joint's constant columns gives its rotation
    (Rodrigues: ``F (I + sin q K + (1 - cos q) K^2)``), its axis in the world, the origin of
    its frame and the direction of the link before it.
    """

    def __init__(self, chain: Any, q: np.ndarray, lengths: np.ndarray | None = None) -> None:
        from robodiag.robot.description import rpy_matrix

        q = np.asarray(q, dtype=float)
        self.lead = q.shape[:-1]
        joints = chain.joints
        flat = q.reshape(-1, q.shape[-1]).T  # (n, S)
        raw = [np.asarray(j.offset, dtype=float) for j in joints[1:]] + [
            np.asarray(chain.tool, dtype=float)]
        norms = [float(np.linalg.norm(o)) for o in raw]
        units = [o / m if m > 0 else 0.0 * o for o, m in zip(raw, norms, strict=True)]
        offsets = raw
        if lengths is not None:
            lengths = np.asarray(lengths, dtype=float)
            offsets = [o * (lengths[i] / m) if m > 0 else o
                       for i, (o, m) in enumerate(zip(raw, norms, strict=True))]
        sin, one_cos = np.sin(flat), 1.0 - np.cos(flat)
        samples = flat.shape[1]
        z = np.empty((len(joints), 3, samples))
        p = np.empty((len(joints), 3, samples))
        d = np.empty((len(joints), 3, samples))
        pos = np.broadcast_to(np.asarray(joints[0].offset, dtype=float)[:, None], (3, samples))
        rot: np.ndarray | None = None  # (3 rows, 3 columns, S)
        for i, joint in enumerate(joints):
            f = rpy_matrix(joint.rpy)
            k = _skew(joint.axis)
            fk = f @ k
            cols = [f, fk, fk @ k, (f @ joint.axis)[:, None]]
            if rot is not None:  # the previous frame also carries the link before this joint
                cols += [offsets[i - 1][:, None], units[i - 1][:, None]]
            parts = np.concatenate(cols, axis=1)  # (3, C)
            if rot is None:
                out = np.broadcast_to(parts[..., None], parts.shape + (samples,))
            else:
                out = parts.T[None] @ rot  # (3 rows, C, S)
                pos = pos + out[:, 10]
                d[i - 1] = out[:, 11]
            rot = out[:, 0:3] + sin[i] * out[:, 3:6] + one_cos[i] * out[:, 6:9]
            z[i] = out[:, 9]
            p[i] = pos
        assert rot is not None  # a chain has at least one joint
        last = np.stack([offsets[-1], units[-1]], axis=0)[None] @ rot  # (3, 2, S)
        d[-1] = last[:, 1]
        self._tool = pos + last[:, 0]  # (3, S)
        self._z, self._p, self._d = z, p, d  # (n, 3, S) joint axes, origins, link directions

    def _out(self, a: np.ndarray) -> np.ndarray:
        """(k..., S) -> (..., k...) in the caller's sample layout."""
        a = np.moveaxis(a, -1, 0)
        return np.ascontiguousarray(a).reshape(self.lead + a.shape[1:])

    @property
    def tool(self) -> np.ndarray:
        """Tool-point position (..., 3)."""
        return self._out(self._tool)

    def take(self, rows: np.ndarray | tuple[np.ndarray, ...]) -> ChainPass:
        """The same pass restricted to `rows` of the leading axes (no new frames)."""
        out = object.__new__(ChainPass)
        key = rows if isinstance(rows, tuple) else (rows,)

        def pick(a: np.ndarray) -> np.ndarray:
            full = a.reshape(a.shape[:-1] + self.lead)[(slice(None),) * (a.ndim - 1) + key]
            out.lead = full.shape[a.ndim - 1:]
            return np.ascontiguousarray(full.reshape(a.shape[:-1] + (-1,)))

        out._tool, out._z, out._p, out._d = (pick(a) for a in (self._tool, self._z, self._p,
                                                               self._d))
        return out

    def _samples(self, x: np.ndarray) -> np.ndarray:
        """Joint values (..., n) of the caller's layout as (n, S)."""
        return np.asarray(x, dtype=float).reshape(-1, self._z.shape[0]).T

    def _columns(self) -> np.ndarray:
        """``z_i x (tool - p_i)`` of every joint: (n, 3, S)."""
        return _cross(self._z, self._tool[None] - self._p)

    def velocity(self, qd: np.ndarray) -> np.ndarray:
        """Tool-point velocity (..., 3), the sum of ``z_i x (tool - p_i) qd_i``."""
        cols = self._columns()
        return self._out((cols * self._samples(qd)[:, None]).sum(axis=0))

    def jacobian(self) -> np.ndarray:
        """Positional Jacobian (..., 3, n): column i is ``z_i x (tool - p_i)``."""
        return self._out(np.swapaxes(self._columns(), 0, 1))

    def bases(self, qd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Tool-point position and velocity per metre of each link: (..., n, 3) each.

        Link i's offset turns with frame i, d_i = R_i û_i; its velocity term is ω_i x d_i with
        ω_i = Σ_{j <= i} qd_j z_j (the tool point is affine in the link lengths). Velocity None
        without `qd`.
        """
        dpos = self._out(self._d)
        if qd is None:
            return dpos, None
        omega = np.cumsum(self._z * self._samples(qd)[:, None], axis=0)
        return dpos, self._out(_cross(omega, self._d))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over axis -2 (3 components, samples last) of broadcastable arrays."""
    a0, a1, a2 = a[..., 0, :], a[..., 1, :], a[..., 2, :]
    b0, b1, b2 = b[..., 0, :], b[..., 1, :], b[..., 2, :]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-2)


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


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
