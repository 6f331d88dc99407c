"""Vectorised kinematics and recursive Newton-Euler dynamics of a ChainSpec (numpy).

Every function takes joint arrays of shape (..., n) and works on all leading rows at once; the
only Python loop is over the n joints. Results are checked against Pinocchio and MuJoCo in the
tests (FK to 1e-9, inverse dynamics to 1e-8).
"""

from __future__ import annotations

import numpy as np

from robodiag.robot.description import ChainSpec, rpy_matrix


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (3,): the arithmetic of ``np.cross`` (the same results
    bit for bit) without its per-call axis handling, which dominates on short arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(a.shape if a.shape == b.shape else np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out


def _times(stack: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``stack @ matrix`` for a stack (..., 3, 3) and one constant (3, 3) matrix as one matrix
    product of all the stack's rows (numpy's stacked product multiplies matrix by matrix): the
    same products, summed in the same order, bit for bit."""
    stack = np.ascontiguousarray(stack)
    return (stack.reshape(-1, 3) @ matrix).reshape(stack.shape)


def _rotate(rot: np.ndarray, v: np.ndarray, finite: bool) -> np.ndarray:
    """``np.einsum("...ij,j->...i", rot, v)`` for a constant vector `v`, bit for bit.

    einsum sums the products from 0.0; a zero coefficient adds a signed zero, which changes no
    sum of finite terms, so with `finite` (every entry of `rot` finite) the terms of zero
    coefficients (axes, offsets and centres of mass along a coordinate axis) are skipped. With
    three terms einsum's own order of summation is kept by calling it.
    """
    used = np.flatnonzero(v)
    if not finite or len(used) == 3:
        return np.einsum("...ij,j->...i", rot, v)
    out = np.zeros(rot.shape[:-1])
    for j in used:
        out += rot[..., j] * v[j]
    return out


def axis_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations about a unit `axis` by `angle` (...,): shape (..., 3, 3) (Rodrigues).

    ``I + sin(angle) K + (1 - cos(angle)) K²``, entry by entry.
    """
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    kk = k @ k
    angle = np.asarray(angle)
    s = np.sin(angle)
    c = np.cos(angle)
    # finite angles: where K and K² are zero the entry is I's (a signed zero added to 0 or 1
    # changes neither); otherwise every entry is computed
    used = (k != 0) | (kk != 0) | (not np.isfinite(angle).all())
    out = np.zeros(angle.shape + (3, 3))
    versine = 1.0 - c
    for a in range(3):
        for b in range(3):
            if used[a, b]:
                np.add(float(a == b) + s * k[a, b], versine * kk[a, b], out=out[..., a, b])
            elif a == b:
                out[..., a, b] = 1.0
    return out


def joint_frames(
    chain: ChainSpec, q: np.ndarray, lengths: np.ndarray | None = None
) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """World rotations (..., 3, 3) and origins (..., 3) of every joint frame, and the tool point.

    `lengths` (n,) rescales each link's offset (joint i -> i+1, last: the tool) to that length.
    """
    q = np.asarray(q, dtype=float)
    offsets = [j.offset for j in chain.joints[1:]] + [chain.tool]
    if lengths is not None:
        lengths = np.asarray(lengths, dtype=float)
        norms = [np.linalg.norm(o) for o in offsets]
        offsets = [
            o * (lengths[i] / norms[i]) if norms[i] > 0 else o for i, o in enumerate(offsets)
        ]
    finite = bool(np.isfinite(q).all())  # then every rotation entry is finite (bounded)
    rot = np.broadcast_to(np.eye(3), q.shape[:-1] + (3, 3))
    pos = np.broadcast_to(chain.joints[0].offset, q.shape[:-1] + (3,))
    rots, poss = [], []
    for i, joint in enumerate(chain.joints):
        if i > 0:
            pos = pos + _rotate(rot, offsets[i - 1], finite)
        fixed = rpy_matrix(joint.rpy)
        # einsum's product with the identity adds signed zeros only: rot + 0.0, bit for bit
        turned = (rot + 0.0 if finite and np.array_equal(fixed, np.eye(3))
                  else np.einsum("...ij,jk->...ik", rot, fixed))
        rot = turned @ axis_rotation(joint.axis, q[..., i])
        rots.append(rot)
        poss.append(pos)
    tool = pos + _rotate(rot, offsets[-1], finite)
    return rots, poss, tool


def ee_position(chain: ChainSpec, q: np.ndarray, lengths: np.ndarray | None = None) -> np.ndarray:
    """World position of the tool point, shape (..., 3)."""
    return joint_frames(chain, q, lengths)[2]


def ee_velocity(
    chain: ChainSpec, q: np.ndarray, qd: np.ndarray, lengths: np.ndarray | None = None
) -> np.ndarray:
    """World linear velocity of the tool point, shape (..., 3)."""
    rots, poss, tool = joint_frames(chain, q, lengths)
    qd = np.asarray(qd, dtype=float)
    vel = np.zeros(tool.shape)
    for i, joint in enumerate(chain.joints):
        z = np.einsum("...ij,j->...i", rots[i], joint.axis)
        vel = vel + _cross(z, tool - poss[i]) * qd[..., i : i + 1]
    return vel


def rnea(
    chain: ChainSpec,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    gravity: np.ndarray | None = None,
    armature: bool = True,
) -> np.ndarray:
    """Joint torques (..., n) of the rigid chain for (q, qd, qdd), world-frame Newton-Euler.

    Includes the tool payload (point mass) and, if `armature`, the reflected rotor inertia.
    """
    q, qd, qdd = (np.asarray(a, dtype=float) for a in (q, qd, qdd))
    g = chain.gravity if gravity is None else np.asarray(gravity, dtype=float)
    rots, poss, tool = joint_frames(chain, q)
    finite = bool(np.isfinite(q).all())
    shape = q.shape[:-1] + (3,)
    w = np.zeros(shape)
    dw = np.zeros(shape)
    acc = np.broadcast_to(-g, shape).copy()  # acceleration of the previous origin (gravity trick)
    prev = np.broadcast_to(chain.joints[0].offset, shape)
    forces, moments, comps, zs = [], [], [], []
    for i, joint in enumerate(chain.joints):
        r = poss[i] - prev
        acc = acc + _cross(dw, r) + _cross(w, _cross(w, r))
        z = _rotate(rots[i], joint.axis, finite)
        dw = dw + z * qdd[..., i : i + 1] + _cross(w, z) * qd[..., i : i + 1]
        w = w + z * qd[..., i : i + 1]
        c = _rotate(rots[i], joint.com, finite)
        a_c = acc + _cross(dw, c) + _cross(w, _cross(w, c))
        inertia = _times(rots[i], joint.inertia) @ np.ascontiguousarray(
            np.swapaxes(rots[i], -1, -2))
        force = joint.mass * a_c
        moment = np.einsum("...ij,...j->...i", inertia, dw) + _cross(
            w, np.einsum("...ij,...j->...i", inertia, w)
        )
        if i == chain.n - 1 and chain.payload > 0:
            rp = tool - poss[i]
            a_p = acc + _cross(dw, rp) + _cross(w, _cross(w, rp))
            f_p = chain.payload * a_p
            # shift the payload force to the link com and add its moment about the com
            moment = moment + _cross(rp - c, f_p)
            force = force + f_p
        forces.append(force)
        moments.append(moment)
        comps.append(c)
        zs.append(z)
        prev = poss[i]
    tau = np.zeros(q.shape)
    f_next = np.zeros(shape)
    n_next = np.zeros(shape)
    for i in range(chain.n - 1, -1, -1):
        r_next = (poss[i + 1] - poss[i]) if i + 1 < chain.n else np.zeros(shape)
        n_i = moments[i] + _cross(comps[i], forces[i]) + n_next + _cross(r_next, f_next)
        f_i = forces[i] + f_next
        tau[..., i] = np.einsum("...i,...i->...", n_i, zs[i])
        if armature:
            tau[..., i] += chain.joints[i].armature * qdd[..., i]
        f_next, n_next = f_i, n_i
    return tau
