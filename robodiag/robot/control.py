"""Joint controller of the robot (PD + model feedforward) and a rigid closed-loop simulation.

The controller (``robot.controller``) is the same in the MuJoCo twin and in `closed_loop`:

    tau = kp (q_ref - q_motor) + kd (qd_ref - qd_motor) + tau_ff(t)

with ``tau_ff`` the inverse dynamics of the planned motion (``feedforward: inverse_dynamics``),
its gravity part only (``gravity``) or zero (``none``), computed on the nominal model. Gains are
given per joint (``kp``, ``kd``) or derived from a closed-loop bandwidth on the home-pose
inertia: ``kp = M_ii w²``, ``kd = 2 zeta w M_ii`` with ``w = 2 pi bandwidth_hz`` (one value or
one per joint).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robodiag.errors import ConfigError

FEEDFORWARDS = ("inverse_dynamics", "gravity", "none")


@dataclass(frozen=True)
class Gains:
    """PD gains per joint (link units) and the feedforward kind."""

    kp: np.ndarray
    kd: np.ndarray
    feedforward: str = "inverse_dynamics"


def controller_gains(robot: Any, cfg: Mapping[str, Any] | None = None) -> Gains:
    """Gains from ``cfg`` (default ``robot.config['controller']``)."""
    cfg = dict(cfg if cfg is not None else robot.config.get("controller") or {})
    n = robot.n_joints
    feedforward = str(cfg.get("feedforward", "inverse_dynamics"))
    if feedforward not in FEEDFORWARDS:
        raise ConfigError(
            f"robot.controller.feedforward '{feedforward}' unknown; use {', '.join(FEEDFORWARDS)}"
        )
    if cfg.get("kp") is not None or cfg.get("kd") is not None:
        kp = np.asarray(cfg.get("kp"), dtype=float)
        kd = np.asarray(cfg.get("kd"), dtype=float)
        if kp.shape != (n,) or kd.shape != (n,):
            raise ConfigError(f"robot.controller.kp and kd must each list {n} gains")
    else:
        bw = np.broadcast_to(np.asarray(cfg.get("bandwidth_hz", 5.0), dtype=float), (n,))
        zeta = float(cfg.get("damping_ratio", 1.0))
        if not (np.all(bw > 0) and zeta > 0):
            raise ConfigError(
                "robot.controller.bandwidth_hz (one value or one per joint) and "
                "damping_ratio must be > 0"
            )
        w = 2 * math.pi * bw
        diag = np.diagonal(robot.mass_matrix(np.zeros(n)))
        kp, kd = diag * w**2, 2 * zeta * w * diag
    if np.any(kp <= 0) or np.any(kd < 0):
        raise ConfigError("robot.controller: kp must be > 0 and kd >= 0 for every joint")
    return Gains(kp=kp, kd=kd, feedforward=feedforward)


def feedforward(
    robot: Any, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, kind: str
) -> np.ndarray:
    """Feedforward torque (samples, n) of the nominal model along the planned motion."""
    if kind == "inverse_dynamics":
        return robot.rnea(q, qd, qdd)
    if kind == "gravity":
        return robot.gravity_torque(q)
    return np.zeros_like(np.asarray(q, dtype=float))


@dataclass
class ClosedLoop:
    """Closed-loop response, arrays (variants, samples, n): q, qd, qdd, tau (motor torque)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray


def closed_loop(
    robot: Any,
    traj: Any,
    gains: Gains | None = None,
    variants: Sequence[Any] | None = None,
    friction: bool = True,
    coulomb_width: float = 1e-2,
) -> ClosedLoop:
    """Simulate the rigid robot(s) tracking `traj` under the PD + feedforward controller.

    Semi-implicit Euler at the trajectory's sample time with ``pinocchio.aba``. `variants`
    are perturbed RobotModels (e.g. ``robot.with_parameters(...)`` over an interval box); the
    controller and its feedforward always use the nominal `robot`. Coulomb friction is smoothed
    as ``coulomb * tanh(qd / coulomb_width)``. Starts on the trajectory at rest.
    """
    import pinocchio as pin

    gains = gains or controller_gains(robot)
    models = list(variants) if variants else [robot]
    dt = float(traj.t[1] - traj.t[0])
    ff = feedforward(robot, traj.q, traj.qd, traj.qdd, gains.feedforward)
    steps, n = traj.q.shape
    out = {k: np.zeros((len(models), steps, n)) for k in ("q", "qd", "qdd", "tau")}
    pins = [m.pinocchio() for m in models]
    coul = np.array([[j.coulomb for j in m.chain.joints] for m in models])
    visc = np.array([[j.viscous for j in m.chain.joints] for m in models])
    limit = np.array([j.torque_limit or np.inf for j in robot.chain.joints])
    q = np.repeat(traj.q[:1], len(models), axis=0)
    qd = np.repeat(traj.qd[:1], len(models), axis=0)
    for k in range(steps):
        tau = gains.kp * (traj.q[k] - q) + gains.kd * (traj.qd[k] - qd) + ff[k]
        tau = np.clip(tau, -limit, limit)
        drive = tau - (coul * np.tanh(qd / coulomb_width) + visc * qd if friction else 0.0)
        qdd = np.stack([pin.aba(m, d, q[v], qd[v], drive[v]) for v, (m, d) in enumerate(pins)])
        out["q"][:, k], out["qd"][:, k], out["qdd"][:, k], out["tau"][:, k] = q, qd, qdd, tau
        qd = qd + dt * qdd
        q = q + dt * qd
    return ClosedLoop(t=traj.t, **out)
