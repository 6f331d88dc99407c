"""Kinematic bounds generator of FPDE (paper 000, Eq. 3 and Algorithm step 3a)."""

from __future__ import annotations

import numpy as np

from robodiag.errors import DataError
from robodiag.registry import component
from robodiag_fpde.checks import check_range
from robodiag_fpde.variables import Kinematics, check_axes, ee_trajectory, variable_names


def check_trajectory(t: np.ndarray, q: np.ndarray, qd: np.ndarray, n_joints: int) -> None:
    """DataError unless t (S,), q and qd (S, n) are finite and consistent with the robot."""
    if q.ndim != 2 or q.shape != qd.shape or q.shape[0] != t.shape[0]:
        raise DataError(
            f"planned motion: q {q.shape}, qd {qd.shape} and t {t.shape} must be (samples, joints)"
        )
    if q.shape[1] != n_joints:
        raise DataError(
            f"planned motion has {q.shape[1]} joints, the robot model has {n_joints}; "
            "record the reference with the same robot"
        )
    if not (np.isfinite(q).all() and np.isfinite(qd).all()):
        raise DataError("planned motion (q_cmd/qd_cmd) contains NaN/inf; re-plan the reference")


@component("bounds", "kinematic")
class KinematicBounds:
    """Kinematic bounds: Td +- k|Td|, Qd +- max(k|Qd|, (10/9)|rep|), Qd' +- k|Qd'|."""

    def __init__(
        self,
        k: float = 0.05,
        repeatability_factor: float = 10.0 / 9.0,
        ee_floor: float = 0.01,
        ee_velocity_floor: float = 0.02,
        joint_velocity_floor: float = 0.02,
    ) -> None:
        self.k = k
        self.repeatability_factor = repeatability_factor
        self.ee_floor = ee_floor
        self.ee_velocity_floor = ee_velocity_floor
        self.joint_velocity_floor = joint_velocity_floor

    def fit(
        self, t: np.ndarray, q: np.ndarray, qd: np.ndarray, robot: Kinematics,
        axes: tuple[str, ...] = ("x", "y"),
    ) -> KinematicBounds:
        """Bounds of the planned motion t (S,), q, qd (S, n) of `robot` along `axes`."""
        check_range(self, ("k", "repeatability_factor", "ee_floor", "ee_velocity_floor",
                           "joint_velocity_floor"), "bounds")
        axes = check_axes(axes)
        t, q, qd = (np.asarray(a, dtype=float) for a in (t, q, qd))
        check_trajectory(t, q, qd, robot.n_joints)
        k = self.k
        td, tdv = ee_trajectory(robot, q, qd, axes)
        rep = self.repeatability_factor * np.abs(np.asarray(robot.repeatability, dtype=float))
        n, a = robot.n_joints, len(axes)
        floor = np.concatenate([np.full(a, self.ee_floor), np.full(a, self.ee_velocity_floor),
                                rep, np.full(n, self.joint_velocity_floor)])
        desired = np.concatenate([td, tdv, q, qd], axis=1)
        half = np.maximum(k * np.abs(desired), floor)
        self.axes_ = axes
        self.variables_ = variable_names(axes, robot.n_joints)
        self.t_ = t
        self.desired_ = desired
        self.lower_ = desired - half
        self.upper_ = desired + half
        self.link_lengths_ = np.asarray(robot.link_lengths, dtype=float).copy()
        return self
