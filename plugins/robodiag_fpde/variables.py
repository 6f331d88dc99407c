"""FPDE variables: end-effector coordinates first, then every joint position and velocity.

The variable order of every FPDE array (bounds, values, filter results) is
``[x, y, (z), xv, yv, (zv), q1..qn, qd1..qdn]``: the end-effector position axes, the
end-effector velocity axes, the joint positions and the joint velocities.
"""

from __future__ import annotations

import math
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

    The sines and versines of the joint angles are computed once; the tool point, its
    velocity, its positional Jacobian and its per-link bases are each computed from them when
    asked (`robodiag_fpde.frames`), and `take` restricts the pass to some samples without new
    trigonometry.
    """

    def __init__(self, chain: Any, q: np.ndarray, lengths: np.ndarray | None = None) -> None:
        from robodiag_fpde.frames import trig

        q = np.asarray(q, dtype=float)
        self.lead = q.shape[:-1]
        self._chain, self._lengths = chain, lengths
        self._angles = trig(_joint_rows(q))  # (2n, S)
        self._tool: list[Any] | None = None  # entries of the tool point, once computed

    def _tool_entries(self) -> list[Any]:
        if self._tool is None:
            from robodiag_fpde.frames import tool_point

            self._tool = tool_point(self._chain, self._angles, self._lengths)
        return self._tool

    @property
    def tool(self) -> np.ndarray:
        """Tool-point position (..., 3)."""
        return _stacked(self._tool_entries(), self.lead)

    def tool_of(self, rows: tuple[np.ndarray, ...]) -> np.ndarray:
        """Tool-point positions (..., 3) of `rows` of the leading axes."""
        shape = np.broadcast_shapes(*(np.shape(r) for r in rows))
        return _stacked([np.reshape(e, self.lead)[rows].ravel() if isinstance(e, np.ndarray)
                         else e for e in self._tool_entries()], shape)

    def take(self, rows: np.ndarray | tuple[np.ndarray, ...]) -> ChainPass:
        """The same pass restricted to `rows` of the leading axes (no new sines)."""
        key = rows if isinstance(rows, tuple) else (rows,)
        out = object.__new__(ChainPass)
        picked = self._angles.reshape((self._angles.shape[0],) + self.lead)[
            (slice(None),) + key]
        out.lead = picked.shape[1:]
        out._chain, out._lengths = self._chain, self._lengths
        out._angles = np.ascontiguousarray(picked.reshape(picked.shape[0], -1))
        out._tool = None
        return out

    def velocity(self, qd: np.ndarray) -> np.ndarray:
        """Tool-point velocity (..., 3), the sum of ``z_i x (tool - p_i) qd_i``."""
        from robodiag_fpde.frames import tool_motion

        tool, velocity = tool_motion(self._chain, self._angles, _joint_rows(qd), self._lengths)
        if self._tool is None:
            self._tool = tool
        return _stacked(velocity, self.lead)

    def jacobian(self) -> np.ndarray:
        """Positional Jacobian (..., 3, n): column i is ``z_i x (tool - p_i)``."""
        from robodiag_fpde.frames import jacobian_entries

        return _stacked(jacobian_entries(self._chain, self._angles, self._lengths), self.lead)

    def bases(self, qd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """Tool-point position and velocity per metre of each link: (..., n, 3) each.

        Link i's offset turns with frame i, d_i = R_i û_i; its velocity term is ω_i x d_i with
        ω_i = Σ_{j <= i} qd_j z_j (the tool point is affine in the link lengths). Velocity None
        without `qd`.
        """
        from robodiag_fpde.frames import link_bases as bases_of

        directions, speeds = bases_of(self._chain, self._angles,
                                      None if qd is None else _joint_rows(qd), self._lengths)
        return (_stacked(directions, self.lead),
                None if speeds is None else _stacked(speeds, self.lead))


def _chain(robot: Kinematics) -> Any:
    """`robot`'s revolute chain (a RobotModel's), or None."""
    chain = getattr(robot, "chain", None)
    if chain is None or not hasattr(chain, "joints") or not hasattr(chain, "tool"):
        return None
    return chain


def _joint_rows(x: np.ndarray) -> np.ndarray:
    """Joint values (..., n) as contiguous rows (n, S)."""
    x = np.asarray(x, dtype=float)
    return np.ascontiguousarray(x.reshape(-1, x.shape[-1]).T)


def _stacked(entries: list[Any], lead: tuple[int, ...]) -> np.ndarray:
    """Entries (arrays (S,) or constants), nested (k,) or (k, m), as one array (..., k) or
    (..., k, m) of the samples' layout `lead`."""
    nested = isinstance(entries[0], list)
    inner = (len(entries), len(entries[0])) if nested else (len(entries),)
    flat = [e for row in entries for e in row] if nested else entries
    out = np.empty((math.prod(lead), len(flat)))
    for k, entry in enumerate(flat):
        out[:, k] = entry
    return out.reshape(lead + inner)


def chain_pass(robot: Kinematics, q: np.ndarray,
               lengths: np.ndarray | None = None) -> ChainPass | None:
    """A `ChainPass` of `robot` (a RobotModel's revolute chain); None for other robots, which
    are asked through the `Kinematics` methods instead."""
    chain = _chain(robot)
    return None if chain is None else ChainPass(chain, q, lengths)


def ee_trajectory(
    robot: Kinematics,
    q: np.ndarray,
    qd: np.ndarray,
    axes: tuple[str, ...],
    lengths: np.ndarray | None = None,
    frames: ChainPass | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """End-effector position and velocity along `axes`, shapes (..., len(axes)) each.

    `frames`: the `ChainPass` of `q` (with `lengths`) where the caller has it already.
    """
    cols = axis_index(axes)
    if frames is not None:
        return frames.tool[..., cols], frames.velocity(qd)[..., cols]
    chain = _chain(robot)
    if chain is not None:  # the tool point and its velocity alone, from one pass
        from robodiag_fpde.frames import tool_motion, trig

        q = np.asarray(q, dtype=float)
        lead = q.shape[:-1]
        tool, velocity = tool_motion(chain, trig(_joint_rows(q)), _joint_rows(qd), lengths)
        return (_stacked([tool[c] for c in cols], lead),
                _stacked([velocity[c] for c in cols], lead))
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
