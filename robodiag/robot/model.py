"""RobotModel: the shared robot model API (kinematics, dynamics, Pinocchio and MuJoCo models)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.robot import kinematics
from robodiag.robot.builders import MjcfParts, mjcf, pinocchio_model
from robodiag.robot.description import ChainSpec, JointSpec, parse_chain


class RobotModel:
    """A serial-chain robot built from one description (the `robot` config node).

    Attributes:
        name, n_joints, planar, gravity (3,), link_lengths (n,), repeatability (n,) rad,
        chain: the parsed ChainSpec; config: the plain robot mapping it came from.
    """

    def __init__(self, chain: ChainSpec, config: Mapping[str, Any] | None = None) -> None:
        self.chain = chain
        self.config = dict(config or {})

    # ------------------------------------------------------------------ facts
    @property
    def name(self) -> str:
        return self.chain.name

    @property
    def n_joints(self) -> int:
        return self.chain.n

    @property
    def planar(self) -> bool:
        return self.chain.planar

    @property
    def gravity(self) -> np.ndarray:
        return self.chain.gravity.copy()

    @property
    def link_offsets(self) -> np.ndarray:
        """Offset vectors (n, 3): joint i -> joint i+1, the last one joint n -> tool point."""
        return np.array([j.offset for j in self.chain.joints[1:]] + [self.chain.tool])

    @property
    def link_lengths(self) -> np.ndarray:
        return np.linalg.norm(self.link_offsets, axis=1)

    @property
    def repeatability(self) -> np.ndarray:
        return np.array([j.repeatability for j in self.chain.joints])

    @property
    def limits(self) -> np.ndarray:
        """Joint limits (n, 2), rad."""
        return np.array([j.limits for j in self.chain.joints])

    @property
    def armature(self) -> np.ndarray:
        return np.array([j.armature for j in self.chain.joints])

    @property
    def belts(self) -> list[bool]:
        """Which joints have an elastic motor-to-link transmission in the twin."""
        return [j.belt is not None for j in self.chain.joints]

    def check_joint(self, joint: int, where: str, what: str = "joint") -> int:
        """0-based index of 1-based `joint` (or link: `what`); ConfigError if the robot lacks it."""
        if isinstance(joint, bool) or not isinstance(joint, int) or not 1 <= joint <= self.n_joints:
            raise ConfigError(
                f"{where}: {what} {joint!r} does not exist on robot '{self.name}' "
                f"({what}s 1..{self.n_joints})"
            )
        return joint - 1

    # ------------------------------------------------------------ kinematics
    def ee_position(self, q: np.ndarray, lengths: np.ndarray | None = None) -> np.ndarray:
        """World tool-point position (..., 3) for q (..., n); `lengths` overrides link lengths."""
        return kinematics.ee_position(self.chain, q, lengths)

    def ee_velocity(
        self, q: np.ndarray, qd: np.ndarray, lengths: np.ndarray | None = None
    ) -> np.ndarray:
        """World tool-point velocity (..., 3)."""
        return kinematics.ee_velocity(self.chain, q, qd, lengths)

    # -------------------------------------------------------------- dynamics
    def rnea(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, armature: bool = True
    ) -> np.ndarray:
        """Inverse dynamics (..., n) of the rigid model, vectorised over rows.

        Numpy Newton-Euler over all rows at once; it equals ``pinocchio.rnea`` of
        ``self.pinocchio()`` (tested to 1e-10), which a per-row loop would call.
        """
        return kinematics.rnea(self.chain, q, qd, qdd, armature=armature)

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        zeros = np.zeros_like(q)
        return self.rnea(q, zeros, zeros)

    def mass_matrix(self, q: np.ndarray, armature: bool = True) -> np.ndarray:
        """Joint-space inertia (..., n, n): column k is the RNEA torque of a unit acceleration
        of joint k without gravity or velocity, all n columns in one vectorised RNEA pass."""
        q = np.asarray(q, dtype=float)
        n = self.n_joints
        rows = np.ascontiguousarray(np.broadcast_to(q, (n,) + q.shape))
        unit = np.ascontiguousarray(
            np.moveaxis(np.broadcast_to(np.eye(n), q.shape[:-1] + (n, n)), -1, 0))
        cols = kinematics.rnea(self.chain, rows, np.zeros_like(rows), unit, np.zeros(3), armature)
        return np.moveaxis(cols, 0, -1)

    def pinocchio(self, armature: bool = True) -> tuple[Any, Any]:
        """Rigid-body Pinocchio (model, data), gravity set, frame ``tool`` at the tool point."""
        return pinocchio_model(self.chain, armature)

    # ----------------------------------------------------------------- MuJoCo
    def mjcf(self, parts: MjcfParts | None = None) -> str:
        """MJCF text of the rigid chain, with what a simulator adds (`parts`)."""
        return mjcf(self.chain, parts)

    def mujoco(self, parts: MjcfParts | None = None) -> Any:
        """Compiled mujoco.MjModel of `mjcf(parts)`."""
        import mujoco

        return mujoco.MjModel.from_xml_string(self.mjcf(parts))

    # -------------------------------------------------------------- variants
    def with_parameters(
        self,
        mass_scale: float | np.ndarray = 1.0,
        length_scale: float | np.ndarray = 1.0,
        friction: float | np.ndarray = 1.0,
        payload: float | None = None,
    ) -> RobotModel:
        """Perturbed copy: link masses/inertias, link lengths (offsets, com) and friction scaled.

        Each argument is a scalar or one value per joint (link i is the one after joint i).
        """
        n = self.n_joints
        ms = np.broadcast_to(np.asarray(mass_scale, dtype=float), (n,))
        ls = np.broadcast_to(np.asarray(length_scale, dtype=float), (n,))
        fs = np.broadcast_to(np.asarray(friction, dtype=float), (n,))
        if np.any(ms <= 0) or np.any(ls <= 0) or np.any(fs < 0):
            raise ConfigError("with_parameters: scales must be positive")
        joints: list[JointSpec] = []
        for i, j in enumerate(self.chain.joints):
            offset = j.offset * (ls[i - 1] if i > 0 else 1.0)
            joints.append(
                replace(
                    j,
                    offset=offset,
                    mass=j.mass * ms[i],
                    com=j.com * ls[i],
                    inertia=j.inertia * ms[i] * ls[i] ** 2,
                    coulomb=j.coulomb * fs[i],
                    viscous=j.viscous * fs[i],
                )
            )
        chain = replace(
            self.chain,
            joints=tuple(joints),
            tool=self.chain.tool * ls[-1],
            payload=self.chain.payload if payload is None else float(payload),
        )
        return RobotModel(chain, self.config)

    def __repr__(self) -> str:
        return f"RobotModel({self.name!r}, n_joints={self.n_joints})"


def load_robot(cfg: Mapping[str, Any]) -> RobotModel:
    """RobotModel from the composed `robot` config node (DictConfig or mapping)."""
    from omegaconf import DictConfig, OmegaConf

    if cfg is None:
        raise ConfigError("no robot selected; add +robot=<name> (e.g. +robot=delta_drv90l)")
    plain: Any = OmegaConf.to_container(cfg, resolve=True) if isinstance(
        cfg, DictConfig) else dict(cfg)
    return RobotModel(parse_chain(plain), plain)
