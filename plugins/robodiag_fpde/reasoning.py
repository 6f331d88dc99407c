"""Component-based reasoning of FPDE: orientation (joint), translational (link) and
modelling faults, only in intervals where the end-effector is faulty (paper 000, step 5)."""

from __future__ import annotations

import numpy as np

from robodiag.registry import component
from robodiag_fpde.checks import check_range
from robodiag_fpde.variables import (
    Kinematics,
    KinematicsPass,
    axis_index,
    ee_trajectory,
    kinematics_pass,
)


def _solve_masked(gram: np.ndarray, rhs: np.ndarray, member: np.ndarray) -> np.ndarray:
    """Least squares restricted to `member` links: (..., n, n), (..., n), (..., n) -> (..., n)."""
    both = member[..., :, None] & member[..., None, :]
    eye = np.eye(gram.shape[-1], dtype=bool)
    a = np.where(both, gram, 0.0) + np.where(eye & ~member[..., None, :], 1.0, 0.0)
    b = np.where(member, rhs, 0.0)
    return np.linalg.solve(a, b[..., None])[..., 0]


@component("reasoner", "component_based")
class ComponentReasoner:
    """Joint faults J<i>, link faults L<i>, else modelling errors M<axis>, per faulty interval."""

    def __init__(
        self,
        link_tolerance: float = 0.05,
        sensitivity_min: float = 0.1,
        explain_fraction: float = 0.5,
        root_ratio: float = 0.1,
        joint_gain: float = 0.1,
        ridge: float = 1e-9,
    ) -> None:
        self.link_tolerance = link_tolerance
        self.sensitivity_min = sensitivity_min
        self.explain_fraction = explain_fraction
        self.root_ratio = root_ratio
        self.joint_gain = joint_gain
        self.ridge = ridge

    def fit(self, robot: Kinematics, axes: tuple[str, ...]) -> ComponentReasoner:
        """Bind the reasoner to a robot's kinematics and the end-effector axes judged."""
        check_range(self, ("link_tolerance", "sensitivity_min", "explain_fraction", "root_ratio",
                           "joint_gain"), "fpde.reasoner", high=1.0)
        self.robot_ = robot
        self.axes_ = tuple(axes)
        self.link_lengths_ = np.asarray(robot.link_lengths, dtype=float).copy()
        return self

    def reason(
        self,
        filtered: dict[str, np.ndarray],
        index: np.ndarray,
        valid: np.ndarray,
        values: np.ndarray,
        desired: np.ndarray,
        half: np.ndarray,
        ee_observed: bool = True,
        consistency: np.ndarray | None = None,
        frames: KinematicsPass | None = None,
    ) -> dict[str, np.ndarray]:
        """Isolate faults in the intervals where an end-effector variable is faulty.

        Args:
            filtered: interval filter result, arrays (C, N, V) in FPDE variable order.
            index, valid: the filter's interval layout (N, L).
            values: (C, S, V) judged (sensor-checked) variables: observed end-effector, joints.
            desired, half: (S, V) centre and half-width of the bounds.
            ee_observed: the end-effector part of `values` is an observation (not joint FK);
                without it there is no link reasoning.
            consistency: (C, N, n) per interval, the largest dynamic residual of each joint in
                units of its healthy threshold (`robodiag_fpde.dynamics`), or None.
            frames: the kinematics pass of the joints of `values` (C, S) where the caller
                has it (`kinematics_pass`); every kinematic quantity of the measured joints is
                taken from it.

        Orientation faults: where some joint is dynamically inconsistent (> 1), those joints
        within `root_ratio` of the worst one; otherwise, among the joints outside their bounds,
        the fewest that explain the end-effector (joints in the set as measured, the others at
        their desired values) until the rest of the deviation is within its bounds.
        Translational faults: see `_links`.

        Returns arrays: ``ee_faulty`` (C, N); ``joint`` (C, N, n); ``joint_explains``
        (C, N, 2A, n) joint i explains end-effector variable e;
        ``link`` (C, N, n); ``link_estimate`` (C, N, n) the length that explains the
        end-effector with the other links at their desired values (NaN where not estimated);
        ``link_explains`` (C, N, 2A, n); ``modelling`` (C, N, 2A).
        """
        n = self.robot_.n_joints
        a = len(self.axes_)
        faulty = filtered["faulty"]
        ee_var = faulty[:, :, : 2 * a]
        ee_faulty = np.asarray(ee_var.any(axis=2))
        joint_pos = faulty[:, :, 2 * a : 2 * a + n]
        joint_vel = faulty[:, :, 2 * a + n : 2 * a + 2 * n]
        q, qd = values[..., 2 * a : 2 * a + n], values[..., 2 * a + n :]
        if frames is None:
            frames = kinematics_pass(self.robot_, q)
        candidates = (joint_pos | joint_vel) & ee_faulty[:, :, None]
        c, nint = ee_faulty.shape
        link = np.zeros((c, nint, n), dtype=bool)
        link_estimate = np.full((c, nint, n), np.nan)
        link_explains = np.zeros((c, nint, 2 * a, n), dtype=bool)
        delta = np.zeros((c, nint, n))
        if ee_observed:
            link, link_estimate, link_explains, delta = self._links(
                ee_faulty, ee_var, index, valid, qd, values[..., :a], values[..., a : 2 * a],
                frames,
            )
        named = None  # the joints named by their dynamics, where some are
        if consistency is not None:
            worst = consistency.max(axis=-1, keepdims=True)
            root = (consistency > 1.0) & (consistency >= self.root_ratio * worst)
            # a joint within its bounds is named only when no translational fault is found
            # (a longer link changes the dynamics of the joint that carries it, too)
            root &= candidates | ~link.any(axis=-1, keepdims=True)
            root &= ee_faulty[:, :, None]
            # the servo settles after a fault ends: no joint inconsistent any more, the joints
            # named in the interval before still explain the motion
            before = np.concatenate([np.zeros_like(root[:, :1]), root[:, :-1]], axis=1)
            settling = ~(consistency > 1.0).any(axis=-1, keepdims=True) & (before & candidates)
            named = root | settling
        # the bounds' greedy explanation only where the dynamics name no joint (it would be
        # replaced there; each interval is explained on its own)
        greedy = candidates if named is None else candidates & ~named.any(axis=-1, keepdims=True)
        joint = self._joints(greedy, index, valid, values, desired, half, delta, frames)
        if named is not None:
            joint = np.where(named.any(axis=-1, keepdims=True), named, joint)

        # sensitivity of each end-effector coordinate to each joint at its characteristic instant
        ci = np.maximum(filtered["ci"][:, :, : 2 * a], 0)  # (C, N, 2A)
        at = frames.take((np.arange(c)[:, None, None], ci))  # (C, N, 2A) instants
        jac = np.abs(at.jacobian()[..., axis_index(self.axes_), :])  # (C, N, 2A, A, n)
        row = np.tile(np.arange(a), 2)
        sens = np.take_along_axis(jac, row[None, None, :, None, None], axis=3)[:, :, :, 0, :]
        sens = sens / np.maximum(sens.max(axis=-1, keepdims=True), 1e-12)
        sensitive = sens >= self.sensitivity_min
        by_kind = np.concatenate(
            [np.repeat(joint_pos[:, :, None, :], a, axis=2),
             np.repeat(joint_vel[:, :, None, :], a, axis=2)],
            axis=2,
        )
        # a joint named by its dynamics while within its own bounds explains by sensitivity
        in_bounds = ~(joint_pos | joint_vel)[:, :, None, :]
        joint_explains = (by_kind | in_bounds) & sensitive & ee_var[..., None]
        joint_explains &= joint[:, :, None, :]

        explained = joint_explains.any(axis=-1) | link_explains.any(axis=-1)
        return {
            "ee_faulty": ee_faulty,
            "joint": joint,
            "joint_explains": joint_explains,
            "link": link,
            "link_estimate": link_estimate,
            "link_explains": link_explains,
            "modelling": ee_var & ~explained,
        }

    def _joints(self, candidates, index, valid, values, desired, half, delta, frames):
        """Greedy minimal set of out-of-bounds joints that explains the end-effector.

        The end-effector predicted for a joint set is the desired one, plus the shift of the
        translational faults found (`delta` (C, N, n) link length errors), plus, for each joint
        in the set, the exact change of the tool point when that joint alone is as measured
        (the superposition is exact to first order in the deviations).
        """
        robot, axes = self.robot_, self.axes_
        n, a = robot.n_joints, len(axes)
        joint = np.zeros(candidates.shape, dtype=bool)
        cyc, itv = np.nonzero(candidates.any(axis=-1))
        if cyc.size == 0:
            return joint
        samples = index[itv]  # (M, L)
        rows = values[cyc[:, None], samples]  # (M, L, V)
        plan = desired[samples]
        mask = valid[itv][:, None, :, None]  # (M, 1, L, 1)
        obs, base = rows[..., : 2 * a][:, None], plan[..., : 2 * a][:, None]
        q_m, q_d = rows[..., 2 * a : 2 * a + n], plan[..., 2 * a : 2 * a + n]
        qd_m, qd_d = rows[..., 2 * a + n :], plan[..., 2 * a + n :]
        cand = candidates[cyc, itv]  # (M, n)
        pair_m, pair_k = np.nonzero(cand)  # only candidate joints get a contribution
        one = np.arange(n)[None, None, :] == pair_k[:, None, None]  # joint k alone as measured
        q_one = np.where(one, q_m[pair_m], q_d[pair_m])  # (P, L, n)
        qd_one = np.where(one, qd_m[pair_m], qd_d[pair_m])
        pos, vel = ee_trajectory(robot, q_one, qd_one, axes)
        contrib = np.zeros((len(cyc), n) + obs.shape[2:])  # (M, n, L, 2A)
        contrib[pair_m, pair_k] = np.concatenate([pos, vel], axis=-1) - base[pair_m, 0]
        shifted = np.flatnonzero(delta[cyc, itv].any(axis=-1))
        if shifted.size:
            cols = axis_index(axes)
            dpos, dvel = (b[..., cols] for b in frames.take(  # (K, L, n, A)
                (cyc[shifted, None], samples[shifted])).bases(qd_m[shifted]))
            shift = np.einsum("klia,ki->kla", np.concatenate([dpos, dvel], axis=-1),
                              delta[cyc[shifted], itv[shifted]])
            base = base.copy()
            base[shifted, 0] += shift
        scale = np.maximum(half[samples][..., : 2 * a], 1e-12)[:, None]
        # in units of the bounds: the deviation no chosen joint explains, and each joint's
        # contribution (padding samples: zero)
        gap = (obs - base) / scale  # (M, 1, L, 2A)
        share = contrib / scale  # (M, n, L, 2A)
        if not mask.all():
            gap, share = np.where(mask, gap, 0.0), np.where(mask, share, 0.0)

        def residual(err):  # (M, K, L, 2A) -> worst and summed squared error (M, K)
            return np.abs(err).max(axis=(2, 3)), np.einsum("mkle,mkle->mk", err, err)

        worst, energy = (x[:, 0] for x in residual(gap))
        need = self.joint_gain * energy  # each joint must explain this share of the deviation
        chosen = np.zeros((len(cyc), n), dtype=bool)
        pick = np.arange(len(cyc))
        for _ in range(n):
            active = worst > 1.0  # some end-effector sample still unexplained
            if not active.any():
                break
            w_new, e_new = residual(gap - share)  # each joint added to those chosen
            e_new = np.where(chosen | ~cand, np.inf, e_new)
            best = e_new.argmin(axis=-1)
            e_best = e_new[pick, best]
            take = active & np.isfinite(e_best) & (energy - e_best >= need)
            chosen[pick[take], best[take]] = True
            worst = np.where(take, w_new[pick, best], worst)
            energy = np.where(take, e_best, energy)
            if not take.any():
                break
            gap = gap - np.where(take[:, None, None, None], share[pick, best][:, None], 0.0)
        joint[cyc, itv] = chosen
        return joint

    def _links(self, ee_faulty, ee_var, index, valid, qd, ee_pos, ee_vel, frames):
        """Translational faults, computed on the samples of the faulty intervals only."""
        robot, axes, lengths = self.robot_, self.axes_, self.link_lengths_
        n, a = robot.n_joints, len(axes)
        c, nint = ee_faulty.shape
        link = np.zeros((c, nint, n), dtype=bool)
        estimate = np.full((c, nint, n), np.nan)
        explains_all = np.zeros((c, nint, 2 * a, n), dtype=bool)
        delta_all = np.zeros((c, nint, n))
        cyc, itv = np.nonzero(ee_faulty)
        if cyc.size == 0:
            return link, estimate, explains_all, delta_all
        rows = (cyc[:, None], index[itv])  # (M, L) samples of each faulty interval
        mask = valid[itv][..., None]  # (M, L, 1)
        cols = axis_index(axes)
        r = np.where(mask, ee_pos[rows] - frames.tool_of(rows)[..., cols], 0.0)  # (M, L, A)
        # a link outside l(1 +- k) moves the tool point by at least k * l: intervals whose
        # observed end-effector stays within half of that of the joint-sensor kinematics
        # cannot hold a translational fault
        gate = 0.5 * self.link_tolerance * lengths[lengths > 0].min()
        off = np.linalg.norm(r, axis=-1, keepdims=True) >= gate  # (M, L, 1)
        keep = off.any(axis=(1, 2))
        cyc, itv, rows = cyc[keep], itv[keep], (rows[0][keep], rows[1][keep])
        if cyc.size == 0:
            return link, estimate, explains_all, delta_all
        # a fault that starts or ends inside the interval: fit the link on the samples where
        # the end-effector is off the joint-sensor kinematics, not on the whole interval
        mask = mask[keep] & off[keep]
        r = np.where(mask, r[keep], 0.0)
        fk, qdg = frames.take(rows), qd[rows]  # of the intervals kept
        vel_model = fk.velocity(qdg)[..., cols]
        dpos, dvel = (b[..., cols] for b in fk.bases(qdg))  # (M, L, n, A)
        rv = np.where(mask, ee_vel[rows] - vel_model, 0.0)
        d = np.where(mask[..., None], dpos, 0.0)
        dv = np.where(mask[..., None], dvel, 0.0)
        gram = np.einsum("mlia,mlka->mik", d, d)
        scale = np.maximum(np.trace(gram, axis1=-2, axis2=-1), 1e-12)
        gram = gram + self.ridge * scale[:, None, None] * np.eye(n)
        rhs = np.einsum("mlia,mla->mi", d, r)
        energy0 = np.einsum("mla,mla->m", r, r)
        single = rhs / np.diagonal(gram, axis1=-2, axis2=-1)  # one link, others as desired
        estimate[cyc, itv] = lengths + single

        # greedy forward selection: add the link that best explains the remaining residual
        chosen = np.zeros(rhs.shape, dtype=bool)
        energy = energy0.copy()
        active = np.ones(len(cyc), dtype=bool)
        eye = np.eye(n, dtype=bool)
        for _ in range(n):
            cand = chosen[:, None, :] | eye  # (M, candidate, n)
            delta = _solve_masked(gram[:, None], rhs[:, None, :], cand)
            e_new = energy0[:, None] - np.einsum("mki,mi->mk", delta, rhs)
            e_new = np.where(chosen, np.inf, e_new)
            best = e_new.argmin(axis=-1)
            pick = np.arange(len(cyc))
            e_best, d_best = e_new[pick, best], delta[pick, best, best]
            out = np.abs(d_best) > self.link_tolerance * lengths[best]
            gain = energy - e_best >= self.explain_fraction * energy
            take = active & out & gain & np.isfinite(e_best) & (energy > 0)
            chosen[pick[take], best[take]] = True
            energy = np.where(take, e_best, energy)
            active &= take
            if not active.any():
                break
        delta = _solve_masked(gram, rhs, chosen)
        found = chosen & (np.abs(delta) > self.link_tolerance * lengths)
        delta = np.where(found, delta, 0.0)

        def explains(res: np.ndarray, basis: np.ndarray) -> np.ndarray:
            got = np.einsum("mlia,mi->mlai", basis, delta) ** 2  # contribution of each link
            need = np.einsum("mla->ma", res**2)
            return (got.sum(axis=1) >= self.explain_fraction * need[..., None]) & found[:, None]

        link[cyc, itv] = found
        explains_all[cyc, itv] = np.concatenate([explains(r, d), explains(rv, dv)], axis=1)
        explains_all &= ee_var[..., None]
        delta_all[cyc, itv] = delta
        return link, estimate, explains_all, delta_all
