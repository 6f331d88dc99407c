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
        self._angles = trig(joint_rows(q))  # (2n, S)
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

        tool, velocity = tool_motion(self._chain, self._angles, joint_rows(qd), self._lengths)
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
                                      None if qd is None else joint_rows(qd), self._lengths)
        return (_stacked(directions, self.lead),
                None if speeds is None else _stacked(speeds, self.lead))


class ModelPass:
    """The `ChainPass` interface for a robot known only by its `Kinematics` methods: the tool
    point and its velocity from ``ee_position``/``ee_velocity``, the Jacobian by central
    differences, the per-link bases from the tool point's affinity in the link lengths."""

    def __init__(self, robot: Kinematics, q: np.ndarray, lengths: np.ndarray | None = None,
                 step: float = 1e-6) -> None:
        self._robot, self._lengths, self._step = robot, lengths, step
        self._q = np.asarray(q, dtype=float)
        self.lead = self._q.shape[:-1]

    @property
    def tool(self) -> np.ndarray:
        return np.asarray(self._robot.ee_position(self._q, lengths=self._lengths))

    def tool_of(self, rows: tuple[np.ndarray, ...]) -> np.ndarray:
        return self.take(rows).tool

    def take(self, rows: np.ndarray | tuple[np.ndarray, ...]) -> ModelPass:
        return ModelPass(self._robot, self._q[rows], self._lengths, self._step)

    def velocity(self, qd: np.ndarray) -> np.ndarray:
        return np.asarray(self._robot.ee_velocity(self._q, qd, lengths=self._lengths))

    def jacobian(self) -> np.ndarray:
        """(..., 3, n), one ``ee_position`` call over every displaced joint."""
        n, q = self._robot.n_joints, self._q
        eye = np.eye(n) * self._step
        both = np.concatenate([q[..., None, :] + eye, q[..., None, :] - eye], axis=-2)
        pos = np.asarray(self._robot.ee_position(both, lengths=self._lengths))  # (..., 2n, 3)
        return np.swapaxes((pos[..., :n, :] - pos[..., n:, :]) / (2 * self._step), -1, -2)

    def bases(self, qd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """(..., n, 3) each: column i is the tool point with link i of unit length and the
        others of zero length, minus that with all of zero length."""
        n = self._robot.n_joints
        units = np.vstack([np.zeros(n), np.eye(n)])  # all zero, then each link alone
        pos = [np.asarray(self._robot.ee_position(self._q, lengths=u)) for u in units]
        dpos = np.stack([p - pos[0] for p in pos[1:]], axis=-2)
        if qd is None:
            return dpos, None
        vel = [np.asarray(self._robot.ee_velocity(self._q, qd, lengths=u)) for u in units]
        return dpos, np.stack([v - vel[0] for v in vel[1:]], axis=-2)


#: One kinematics pass of some joint values, whichever the robot.
KinematicsPass = ChainPass | ModelPass


def revolute_chain(robot: Kinematics) -> Any:
    """`robot`'s revolute chain (a RobotModel's), or None."""
    chain = getattr(robot, "chain", None)
    if chain is None or not hasattr(chain, "joints") or not hasattr(chain, "tool"):
        return None
    return chain


def joint_rows(x: np.ndarray) -> np.ndarray:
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


def kinematics_pass(robot: Kinematics, q: np.ndarray,
                    lengths: np.ndarray | None = None) -> KinematicsPass:
    """One kinematics pass of `robot` over joint values `q` (..., n): a `ChainPass` of a
    RobotModel's revolute chain, a `ModelPass` of another robot."""
    chain = revolute_chain(robot)
    return ChainPass(chain, q, lengths) if chain is not None else ModelPass(robot, q, lengths)


def ee_trajectory(
    robot: Kinematics,
    q: np.ndarray,
    qd: np.ndarray,
    axes: tuple[str, ...],
    lengths: np.ndarray | None = None,
    frames: KinematicsPass | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """End-effector position and velocity along `axes`, shapes (..., len(axes)) each.

    `frames`: the pass of `q` (with `lengths`) where the caller has it already.
    """
    cols = axis_index(axes)
    fk = frames if frames is not None else kinematics_pass(robot, q, lengths)
    velocity = fk.velocity(qd)[..., cols]  # first: a ChainPass keeps the tool point it makes
    return fk.tool[..., cols], velocity


def link_bases(
    robot: Kinematics, q: np.ndarray, qd: np.ndarray, axes: tuple[str, ...],
    velocity: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """End-effector position/velocity per metre of each link: shapes (..., n, axes).

    The tool point of a serial chain whose link offsets are scaled to some lengths is affine
    in the lengths. `velocity=False`: positions only (None).
    """
    cols = axis_index(axes)
    dpos, dvel = kinematics_pass(robot, q).bases(qd if velocity else None)
    return dpos[..., cols], None if dvel is None else dvel[..., cols]


def jacobian(robot: Kinematics, q: np.ndarray, axes: tuple[str, ...]) -> np.ndarray:
    """Positional Jacobian of the tool point: (..., axes, n)."""
    return kinematics_pass(robot, q).jacobian()[..., axis_index(axes), :]
