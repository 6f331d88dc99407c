"""Dynamic bounds generator of FPDE: the envelope over an interval-parameter box of the
closed-loop response and of the inverse-dynamics torque (paper 000, Algorithm step 3b)."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.registry import component
from robodiag_fpde.bounds_kinematic import check_trajectory
from robodiag_fpde.checks import check_range
from robodiag_fpde.variables import check_axes, ee_trajectory, variable_names


def parameter_box(
    n: int, mass: float, length: float, friction: float, samples: int, seed: int
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(mass, length, friction) scale vectors: the nominal point, the 8 corners of the box with
    one common scale per parameter, and `samples` seeded per-joint random points in the box.
    Friction scales are clipped at 0 (friction cannot be negative)."""
    nominal = (np.ones(n), np.ones(n), np.ones(n))
    points = [nominal]
    for sm, sl, sf in itertools.product((-1.0, 1.0), repeat=3):
        points.append((np.full(n, 1 + sm * mass), np.full(n, 1 + sl * length),
                       np.full(n, max(0.0, 1 + sf * friction))))
    rng = np.random.default_rng(seed)
    for _ in range(samples):
        u = rng.uniform(-1.0, 1.0, size=(3, n))
        points.append((1 + u[0] * mass, 1 + u[1] * length, np.maximum(0.0, 1 + u[2] * friction)))
    return points


@component("bounds", "dynamic")
class DynamicBounds:
    """Envelope of closed-loop response and torque over masses, lengths, friction in tolerance."""

    def __init__(
        self,
        mass_tolerance: float = 0.05,
        length_tolerance: float = 0.005,
        friction_tolerance: float = 0.5,
        samples: int = 0,
        seed: int = 0,
        repeatability_factor: float = 10.0 / 9.0,
        ee_floor: float = 0.01,
        ee_velocity_floor: float = 0.02,
        joint_velocity_floor: float = 0.02,
        torque_floor: float = 0.05,
    ) -> None:
        self.mass_tolerance = mass_tolerance
        self.length_tolerance = length_tolerance
        self.friction_tolerance = friction_tolerance
        self.samples = samples
        self.seed = seed
        self.repeatability_factor = repeatability_factor
        self.ee_floor = ee_floor
        self.ee_velocity_floor = ee_velocity_floor
        self.joint_velocity_floor = joint_velocity_floor
        self.torque_floor = torque_floor

    def fit(
        self, t: np.ndarray, q: np.ndarray, qd: np.ndarray, robot: Any,
        axes: tuple[str, ...] = ("x", "y"),
    ) -> DynamicBounds:
        """Simulate `robot` (a RobotModel) over the parameter box tracking the planned motion."""
        from robodiag.robot.control import closed_loop
        from robodiag.robot.motion import Trajectory

        check_range(self, ("mass_tolerance", "length_tolerance", "friction_tolerance", "samples",
                           "repeatability_factor", "ee_floor", "ee_velocity_floor",
                           "joint_velocity_floor", "torque_floor"), "bounds")
        if self.mass_tolerance >= 1 or self.length_tolerance >= 1:
            raise ConfigError("bounds.mass_tolerance and bounds.length_tolerance must be < 1")
        axes = check_axes(axes)
        t, q, qd = (np.asarray(a, dtype=float) for a in (t, q, qd))
        n = robot.n_joints
        check_trajectory(t, q, qd, n)
        dt = float(t[1] - t[0])
        qdd = np.gradient(qd, dt, axis=0)
        box = parameter_box(n, self.mass_tolerance, self.length_tolerance,
                            self.friction_tolerance, self.samples, self.seed)
        variants = [robot.with_parameters(mass_scale=m, length_scale=s, friction=f)
                    for m, s, f in box]
        response = closed_loop(robot, Trajectory(t=t, q=q, qd=qd, qdd=qdd), variants=variants)
        groups = []
        for v, model in enumerate(variants):
            pos, vel = ee_trajectory(model, response.q[v], response.qd[v], axes)
            groups.append(np.concatenate([pos, vel, response.q[v], response.qd[v]], axis=1))
        stack = np.stack(groups)  # (variants, S, V)
        a = len(axes)
        rep = self.repeatability_factor * np.abs(np.asarray(robot.repeatability, dtype=float))
        margin = np.concatenate([np.full(a, self.ee_floor), np.full(a, self.ee_velocity_floor),
                                 rep, np.full(n, self.joint_velocity_floor)])
        torque = np.concatenate(
            [response.tau] + [model.rnea(q, qd, qdd)[None] for model in variants], axis=0
        )
        self.axes_ = axes
        self.variables_ = variable_names(axes, n)
        self.t_ = t
        self.parameter_points_ = len(box)
        self.desired_ = stack[0]
        self.lower_ = stack.min(axis=0) - margin
        self.upper_ = stack.max(axis=0) + margin
        self.tau_desired_ = response.tau[0]
        self.tau_lower_ = torque.min(axis=0) - self.torque_floor
        self.tau_upper_ = torque.max(axis=0) + self.torque_floor
        self.link_lengths_ = np.asarray(robot.link_lengths, dtype=float).copy()
        return self
