"""Kinematics and inverse dynamics of a serial revolute chain over many samples.

Written once on entries (`robodiag_fpde.tape`): per chain, the constants fold away the terms
its geometry makes zero or trivial (of a chain whose joints turn about coordinate axes, a
planar arm say, a few operations per joint are left of a full 3 x 3 product per sample), and
the operations left are replayed on the samples. The results equal those of the robot model
(``robodiag.robot.kinematics``) to rounding; the tests compare them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robodiag_fpde.tape import (
    Entry,
    Matrix,
    Program,
    Tape,
    Vector,
    add,
    cross,
    dot,
    minus,
    mul,
    plus,
    rotate,
    rotate_back,
    scaled,
    times,
)


@dataclass(frozen=True)
class JointConstants:
    """What one joint contributes, in the frame before it: its fixed rotation F, F K and F K²
    (K the skew matrix of its axis: the joint's rotation is ``F + sin q F K + (1 - cos q) F K²``)
    as nested lists of floats, its axis in its own frame, the offset and unit direction of the
    link before it (none for the first), and its link's mass, centre of mass and inertia about
    it (own frame) and reflected rotor inertia."""

    fixed: list[list[float]]
    fixed_k: list[list[float]]
    fixed_kk: list[list[float]]
    axis: list[float]
    offset: list[float] | None
    unit: list[float] | None
    mass: float
    com: list[float]
    inertia: list[list[float]]
    armature: float


@dataclass(frozen=True)
class ChainConstants:
    """A chain's constants: per joint, the base position, the tool offset and its direction,
    the tool's point mass and gravity."""

    joints: tuple[JointConstants, ...]
    base: list[float]
    tool_offset: list[float]
    tool_unit: list[float]
    payload: float
    gravity: list[float]
    programs: dict[str, Program] = field(default_factory=dict, compare=False)


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


#: Constants of the chains seen last, by (id of the chain, lengths): (chain, constants). The
#: chain is kept with them, so an id is never that of another chain.
_CONSTANTS: dict[tuple[int, tuple[float, ...] | None], tuple[Any, ChainConstants]] = {}
_KEPT = 8


def chain_constants(chain: Any, lengths: np.ndarray | None = None) -> ChainConstants:
    """The constants of `chain` whose link offsets (joint i -> i+1, last: the tool) are
    rescaled to `lengths` (n,), or as described; computed once per chain and lengths."""
    key = (id(chain), None if lengths is None else tuple(np.asarray(lengths, float).tolist()))
    hit = _CONSTANTS.get(key)
    if hit is not None and hit[0] is chain:
        return hit[1]
    made = _chain_constants(chain, lengths)
    if len(_CONSTANTS) >= _KEPT:
        _CONSTANTS.pop(next(iter(_CONSTANTS)))
    _CONSTANTS[key] = (chain, made)
    return made


def _chain_constants(chain: Any, lengths: np.ndarray | None) -> ChainConstants:
    from robodiag.robot.description import rpy_matrix

    joints = chain.joints
    raw = [np.asarray(j.offset, dtype=float) for j in joints[1:]] + [
        np.asarray(chain.tool, dtype=float)]
    norms = [float(np.linalg.norm(o)) for o in raw]
    units = [o / m if m > 0 else 0.0 * o for o, m in zip(raw, norms, strict=True)]
    offsets = raw
    if lengths is not None:
        lengths = np.asarray(lengths, dtype=float)
        offsets = [o * (lengths[i] / m) if m > 0 else o
                   for i, (o, m) in enumerate(zip(raw, norms, strict=True))]
    out = []
    for i, joint in enumerate(joints):
        f = rpy_matrix(joint.rpy)
        axis = np.asarray(joint.axis, dtype=float)
        k = _skew(axis)
        out.append(JointConstants(
            f.tolist(), (f @ k).tolist(), (f @ k @ k).tolist(), axis.tolist(),
            offsets[i - 1].tolist() if i else None,
            units[i - 1].tolist() if i else None, float(joint.mass),
            np.asarray(joint.com, dtype=float).tolist(),
            np.asarray(joint.inertia, dtype=float).tolist(), float(joint.armature)))
    return ChainConstants(tuple(out), np.asarray(joints[0].offset, dtype=float).tolist(),
                          offsets[-1].tolist(), units[-1].tolist(),
                          float(getattr(chain, "payload", 0.0)),
                          np.asarray(chain.gravity, dtype=float).tolist())


def _frames(chain_k: ChainConstants, sin: Sequence[Entry], versine: Sequence[Entry]
            ) -> tuple[list[tuple[Matrix, Vector]], Vector]:
    """Every joint's world rotation (after its turn) and origin, and the tool point, of
    joints whose angles have sines `sin` and versines (1 - cos) `versine`."""
    rot: Matrix = [[float(a == b) for b in range(3)] for a in range(3)]
    pos: Vector = list(chain_k.base)
    frames = []
    for i, joint in enumerate(chain_k.joints):
        if joint.offset is not None:
            pos = plus(pos, rotate(rot, joint.offset))
        turn = [[add(add(f, mul(sin[i], fk)), mul(versine[i], fkk))
                 for f, fk, fkk in zip(*rows, strict=True)]
                for rows in zip(joint.fixed, joint.fixed_k, joint.fixed_kk, strict=True)]
        rot = times(rot, turn)
        frames.append((rot, pos))
    return frames, plus(pos, rotate(rot, chain_k.tool_offset))


def _jacobian_program(chain_k: ChainConstants) -> Program:
    """Inputs: the joints' sines, then their versines; outputs: the positional Jacobian of the
    tool point, 3 rows of n columns, column i ``z_i x (tool - p_i)``."""
    n = len(chain_k.joints)
    tape = Tape(2 * n)
    angles = tape.symbols()
    frames, tool = _frames(chain_k, angles[:n], angles[n:])
    columns = [cross(rotate(rot, joint.axis), minus(tool, pos))
               for joint, (rot, pos) in zip(chain_k.joints, frames, strict=True)]
    return tape.program([[column[a] for column in columns] for a in range(3)])


def _bases_program(chain_k: ChainConstants, velocity: bool) -> Program:
    """Inputs: the joints' sines, versines and (with `velocity`) velocities; outputs: per link
    (n), the tool point's position per metre of the link, its direction d_i = R_i u_i (3),
    and with `velocity` the velocity per metre, ω_i x d_i with ω_i = Σ_{j <= i} qd_j z_j."""
    n = len(chain_k.joints)
    tape = Tape((3 if velocity else 2) * n)
    inputs = tape.symbols()
    frames, _ = _frames(chain_k, inputs[:n], inputs[n:2 * n])
    units = [j.unit for j in chain_k.joints[1:] if j.unit is not None] + [chain_k.tool_unit]
    directions = [rotate(rot, unit) for unit, (rot, _) in zip(units, frames, strict=True)]
    if not velocity:
        return tape.program(directions)
    omega: Vector = [0.0, 0.0, 0.0]
    speeds = []
    for i, (joint, (rot, _)) in enumerate(zip(chain_k.joints, frames, strict=True)):
        omega = plus(omega, scaled(rotate(rot, joint.axis), inputs[2 * n + i]))
        speeds.append(cross(omega, directions[i]))
    return tape.program([directions, speeds])


def _position_program(chain_k: ChainConstants) -> Program:
    """Inputs: the joints' sines, then their versines; outputs: the tool point (3)."""
    n = len(chain_k.joints)
    tape = Tape(2 * n)
    angles = tape.symbols()
    return tape.program(_frames(chain_k, angles[:n], angles[n:])[1])


def _tool_program(chain_k: ChainConstants) -> Program:
    """Inputs: the joints' sines, versines and velocities; outputs: the tool point (3) and its
    velocity (3), the sum over the joints of ``qd_i z_i x (tool - p_i)``."""
    n = len(chain_k.joints)
    tape = Tape(3 * n)
    inputs = tape.symbols()
    frames, tool = _frames(chain_k, inputs[:n], inputs[n:2 * n])
    velocity: Vector = [0.0, 0.0, 0.0]
    for i, (joint, (rot, pos)) in enumerate(zip(chain_k.joints, frames, strict=True)):
        lever = cross(rotate(rot, joint.axis), minus(tool, pos))
        velocity = plus(velocity, scaled(lever, inputs[2 * n + i]))
    return tape.program([tool, velocity])


def _dynamics_program(chain_k: ChainConstants, armature: bool) -> Program:
    """Inputs: the joints' sines, versines, velocities and accelerations; outputs: the joint
    torques (n) of world-frame Newton-Euler, the gravity trick, the tool's point mass, and
    with `armature` the reflected rotor inertia."""
    n = len(chain_k.joints)
    tape = Tape(4 * n)
    inputs = tape.symbols()
    sin, versine, qd, qdd = (inputs[k * n:(k + 1) * n] for k in range(4))
    frames, tool = _frames(chain_k, sin, versine)
    w: Vector = [0.0, 0.0, 0.0]
    dw: Vector = [0.0, 0.0, 0.0]
    acc: Vector = [-g + 0.0 for g in chain_k.gravity]  # the base accelerates against gravity
    prev: Vector = list(chain_k.base)
    forces, moments, coms, axes = [], [], [], []
    for i, (joint, (rot, pos)) in enumerate(zip(chain_k.joints, frames, strict=True)):
        r = minus(pos, prev)
        acc = plus(acc, plus(cross(dw, r), cross(w, cross(w, r))))
        z = rotate(rot, joint.axis)
        dw = plus(dw, plus(scaled(z, qdd[i]), scaled(cross(w, z), qd[i])))
        w = plus(w, scaled(z, qd[i]))
        c = rotate(rot, joint.com)
        force = scaled(plus(acc, plus(cross(dw, c), cross(w, cross(w, c)))), joint.mass)
        inertia_dw = rotate(rot, rotate(joint.inertia, rotate_back(rot, dw)))
        inertia_w = rotate(rot, rotate(joint.inertia, rotate_back(rot, w)))
        moment = plus(inertia_dw, cross(w, inertia_w))
        if i == n - 1 and chain_k.payload > 0:
            rp = minus(tool, pos)
            f_p = scaled(plus(acc, plus(cross(dw, rp), cross(w, cross(w, rp)))),
                         chain_k.payload)
            moment = plus(moment, cross(minus(rp, c), f_p))
            force = plus(force, f_p)
        forces.append(force)
        moments.append(moment)
        coms.append(c)
        axes.append(z)
        prev = pos
    tau: list[Entry] = [0.0] * n
    f_next: Vector = [0.0, 0.0, 0.0]
    n_next: Vector = [0.0, 0.0, 0.0]
    for i in range(n - 1, -1, -1):
        moment = plus(plus(moments[i], cross(coms[i], forces[i])), n_next)
        if i + 1 < n:
            moment = plus(moment, cross(minus(frames[i + 1][1], frames[i][1]), f_next))
        f_next, n_next = plus(forces[i], f_next), moment
        tau[i] = dot(moment, axes[i])
        if armature:
            tau[i] = add(tau[i], mul(qdd[i], chain_k.joints[i].armature))
    return tape.program(tau)


def program(chain_k: ChainConstants, name: str) -> Program:
    """The chain's program `name` (``position``, ``tool``, ``jacobian``, ``directions``,
    ``bases``, ``dynamics``, ``dynamics+armature``), recorded on first use."""
    found = chain_k.programs.get(name)
    if found is None:
        build = {"position": _position_program, "tool": _tool_program,
                 "jacobian": _jacobian_program,
                 "directions": lambda k: _bases_program(k, velocity=False),
                 "bases": lambda k: _bases_program(k, velocity=True),
                 "dynamics": lambda k: _dynamics_program(k, armature=False),
                 "dynamics+armature": lambda k: _dynamics_program(k, armature=True)}[name]
        found = chain_k.programs[name] = build(chain_k)
    return found


def trig(flat: np.ndarray) -> np.ndarray:
    """Sines then versines (1 - cos) of joint values (n, S): (2n, S), what the frames read.

    Both from the tangent of the half angle t: ``sin q = 2t / (1 + t²)``, ``1 - cos q =
    2t² / (1 + t²)``, within two units in the last place of numpy's sine and cosine; numpy's
    tangent costs a fraction of its sine and cosine.
    """
    n = flat.shape[0]
    out = np.empty((2 * n, flat.shape[1]))
    half = np.tan(0.5 * flat)
    scale = 2.0 / (1.0 + half * half)
    np.multiply(half, scale, out=out[:n])
    np.multiply(half * half, scale, out=out[n:])
    return out


def jacobian_entries(chain: Any, angles: np.ndarray, lengths: np.ndarray | None = None
                     ) -> list[list[Any]]:
    """The tool point's positional Jacobian, 3 rows of n entries, of joints whose `trig` is
    `angles` (2n, S)."""
    return program(chain_constants(chain, lengths), "jacobian").run(list(angles))


def link_bases(chain: Any, angles: np.ndarray, qd: np.ndarray | None = None,
               lengths: np.ndarray | None = None) -> tuple[list[Any], list[Any] | None]:
    """Per link, the tool point's position and (with `qd` (n, S)) velocity per metre of the
    link, n x 3 entries each, of joints whose `trig` is `angles` (2n, S)."""
    chain_k = chain_constants(chain, lengths)
    if qd is None:
        return program(chain_k, "directions").run(list(angles)), None
    directions, speeds = program(chain_k, "bases").run([*angles, *qd])
    return directions, speeds


def tool_point(chain: Any, angles: np.ndarray, lengths: np.ndarray | None = None
               ) -> list[Any]:
    """The tool point, 3 entries (arrays (S,) or constants), of joints whose `trig` is
    `angles` (2n, S)."""
    return program(chain_constants(chain, lengths), "position").run(list(angles))


def tool_motion(
    chain: Any, angles: np.ndarray, qd: np.ndarray, lengths: np.ndarray | None = None
) -> tuple[list[Any], list[Any]]:
    """The tool point and its velocity, each 3 entries (arrays (S,) or constants), of joints
    whose `trig` is `angles` (2n, S) moving at `qd` (n, S)."""
    tool, velocity = program(chain_constants(chain, lengths), "tool").run([*angles, *qd])
    return tool, velocity


def inverse_dynamics(
    chain: Any, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, armature: bool = True
) -> np.ndarray:
    """Joint torques (n, S) of joint positions, velocities and accelerations (n, S) each, as
    the robot model's ``rnea``: world-frame Newton-Euler with the tool's point mass and, if
    `armature`, the reflected rotor inertia."""
    chain_k = chain_constants(chain)
    recorded = program(chain_k, "dynamics+armature" if armature else "dynamics")
    tau = np.empty(np.shape(q))
    for row, torque in zip(tau, recorded.run([*trig(q), *qd, *qdd]), strict=True):
        row[...] = torque  # an array (S,) or a constant
    return tau
