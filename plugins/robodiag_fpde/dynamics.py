"""Dynamic consistency of each joint: the residual of its row of the closed-loop model.

With the measured state, a healthy joint satisfies ``M(q) qdd + h(q, qd) + f(qd) = tau_ctrl``
row by row, where ``tau_ctrl`` is the nominal controller law (PD on the planned motion plus its
feedforward, ``robodiag.robot.control``). A joint whose own behaviour changed (friction, a
collision on it, a servo fault) violates its row; a joint that only follows the coupling of a
faulty neighbour does not. FPDE uses this to name the joint behind an orientation fault.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def has_dynamics(robot: Any) -> bool:
    """True when `robot` offers what the residual needs (a RobotModel does)."""
    return all(hasattr(robot, k) for k in ("rnea", "mass_matrix", "chain", "config"))


def plan_feedforward(
    robot: Any, q_cmd: np.ndarray, qd_cmd: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nominal controller on the planned motion: feedforward torque (S, n), kp, kd (n,)."""
    from robodiag.robot.control import controller_gains, feedforward

    gains = controller_gains(robot)
    qdd_cmd = np.gradient(qd_cmd, dt, axis=0)
    tau_ff = feedforward(robot, q_cmd, qd_cmd, qdd_cmd, gains.feedforward)
    return tau_ff, gains.kp, gains.kd


def control_residual(
    robot: Any,
    q: np.ndarray,
    qd: np.ndarray,
    q_cmd: np.ndarray,
    qd_cmd: np.ndarray,
    tau_ff: np.ndarray,
    dt: float,
    window: int = 25,
    gains: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Smoothed closed-loop model residual per joint, (..., S, n) N*m.

    q, qd: (..., S, n) measured; q_cmd, qd_cmd, tau_ff: the planned motion and its feedforward
    (`plan_feedforward`), broadcastable to q. Time runs along axis -2. The acceleration is the
    central difference of qd and the residual is averaged over `window` samples, so that every
    term of the model sees the same smoothing (the residual is linear in qdd). `gains`:
    (kp, kd) of the controller, default `robodiag.robot.control.controller_gains(robot)`.
    """
    from scipy.ndimage import uniform_filter1d

    from robodiag.robot.control import controller_gains

    if gains is None:
        found = controller_gains(robot)
        gains = (found.kp, found.kd)
    kp, kd = (np.asarray(g, dtype=float) for g in gains)
    tau = kp * (q_cmd - q) + kd * (qd_cmd - qd) + tau_ff
    limit = np.array([j.torque_limit or np.inf for j in robot.chain.joints])
    tau = np.clip(tau, -limit, limit)
    coulomb = np.array([j.coulomb for j in robot.chain.joints])
    viscous = np.array([j.viscous for j in robot.chain.joints])
    qdd = np.gradient(qd, dt, axis=-2)
    model = _inverse_dynamics(robot, q, qd, qdd) + coulomb * np.tanh(qd / 1e-2) + viscous * qd
    return uniform_filter1d(model - tau, max(int(window), 1), axis=-2, mode="nearest")


def _inverse_dynamics(robot: Any, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """The robot's joint torques (..., n): of a revolute chain by FPDE's own Newton-Euler
    (`robodiag_fpde.frames`), of another robot by its ``rnea``."""
    from robodiag_fpde.frames import inverse_dynamics
    from robodiag_fpde.variables import joint_rows, revolute_chain

    chain = revolute_chain(robot)
    if chain is None:
        return np.asarray(robot.rnea(q, qd, qdd))
    tau = inverse_dynamics(chain, joint_rows(q), joint_rows(qd), joint_rows(qdd))
    return tau.T.reshape(np.shape(q))


def residual_threshold(residual: np.ndarray, margin: float, floor: float = 1e-3) -> np.ndarray:
    """Per-joint threshold (n,) from healthy residuals (C, S, n): margin x the largest one."""
    return margin * np.abs(residual).max(axis=(0, 1)) + floor
