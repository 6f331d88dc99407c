"""Fault models of the digital twin, registered as ``fault`` components.

Each fault has a ``severity`` (>= 0, units per fault below), an ``onset`` (s from the cycle
start) and a ``duration`` (s, None = to the end of the cycle), and acts in one of three places:

- physics parameters (piecewise constant over the cycle; the twin re-builds its model for each
  time segment): ``friction``, ``belt_looseness``, ``link_deflection``, ``payload``;
- the control path (a signal per physics step): ``servo_offset``, ``collision``;
- the sensor model (the recorded channel only; the servo keeps its healthy feedback):
  ``encoder_bias``, ``encoder_drift``, ``encoder_stuck``, ``encoder_noise``.

Ground truth (`truth`): the component the fault belongs to (``J5``, ``L2``, ``S:q_fb_1``,
``P``, ``C``), true on the samples where the fault is active.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.registry import component, create_from_config
from robodiag_sim.config import plain


@dataclass
class TwinParams:
    """Physical parameters of one time segment of a cycle, relative to the nominal robot."""

    n: int
    friction_scale: np.ndarray = field(init=False)
    friction_add: np.ndarray = field(init=False)
    belt_tension: np.ndarray = field(init=False)
    backlash: np.ndarray = field(init=False)
    length_scale: np.ndarray = field(init=False)
    payload: float = 0.0

    def __post_init__(self) -> None:
        self.friction_scale = np.ones((self.n, 2))
        self.friction_add = np.zeros((self.n, 2))
        self.belt_tension = np.ones(self.n)
        self.backlash = np.zeros(self.n)
        self.length_scale = np.ones(self.n)


class Fault:
    """Base: severity, onset, duration and the active mask; subclasses act somewhere."""

    where = "physics"  # physics | control | sensor

    def __init__(
        self, severity: float = 1.0, onset: float = 0.0, duration: float | None = None
    ) -> None:
        self.severity = severity
        self.onset = onset
        self.duration = duration

    # ----------------------------------------------------------------- checks
    def check(self, robot: Any, where: str) -> None:
        """ConfigError for a fault the robot cannot have or with bad timing/severity."""
        name = getattr(self, "registered_name", type(self).__name__)
        if not (isinstance(self.severity, (int, float)) and math.isfinite(self.severity)):
            raise ConfigError(f"{where}: severity of fault '{name}' must be a number")
        if self.severity < 0:
            raise ConfigError(
                f"{where}: severity of fault '{name}' is {self.severity}; it must be >= 0"
            )
        if self.onset < 0:
            raise ConfigError(
                f"{where}: onset of fault '{name}' is {self.onset} s; it must be >= 0"
            )
        if self.duration is not None and self.duration <= 0:
            raise ConfigError(
                f"{where}: duration of fault '{name}' must be > 0 s or null (to the end)"
            )

    @property
    def end(self) -> float:
        return math.inf if self.duration is None else self.onset + self.duration

    def active(self, t: np.ndarray) -> np.ndarray:
        """Bool mask of the instants `t` (s) where the fault acts."""
        return (t >= self.onset) & (t < self.end)

    def component(self) -> str:
        raise NotImplementedError

    def boundaries(self) -> list[float]:
        """Instants where the physics parameters change (physics faults only)."""
        return [self.onset] + ([] if self.duration is None else [self.end])

    # ----------------------------------------------------------- fault action
    def apply(self, params: TwinParams) -> None:
        """Change the physics parameters of a segment where the fault is active."""

    def setpoint(self, t: np.ndarray, n: int) -> np.ndarray | None:
        """Servo setpoint offset (steps, n) rad, or None."""
        return None

    def disturbance(self, t: np.ndarray, n: int) -> np.ndarray | None:
        """External joint torque (steps, n) N·m on the link side, or None."""
        return None

    def corrupt(
        self, channels: dict[str, np.ndarray], t: np.ndarray, rngs: list[np.random.Generator]
    ) -> None:
        """Corrupt recorded channels (name -> (cycles, samples)) in place; one rng per cycle."""


class JointFault(Fault):
    def __init__(
        self, joint: int, severity: float = 1.0, onset: float = 0.0, duration: float | None = None
    ) -> None:
        super().__init__(severity, onset, duration)
        self.joint = joint

    def check(self, robot: Any, where: str) -> None:
        super().check(robot, where)
        self.index_ = robot.check_joint(self.joint, where)

    def component(self) -> str:
        return f"J{self.joint}"


@component("fault", "friction")
class Friction(JointFault):
    """Joint friction increase: Coulomb + viscous x (1 + severity), plus `coulomb`/`viscous`."""

    def __init__(
        self,
        joint: int,
        severity: float = 2.0,
        onset: float = 0.0,
        duration: float | None = None,
        coulomb: float = 0.0,
        viscous: float = 0.0,
    ) -> None:
        super().__init__(joint, severity, onset, duration)
        self.coulomb = coulomb
        self.viscous = viscous

    def check(self, robot: Any, where: str) -> None:
        super().check(robot, where)
        if self.coulomb < 0 or self.viscous < 0:
            raise ConfigError(f"{where}: extra coulomb/viscous friction must be >= 0")

    def apply(self, params: TwinParams) -> None:
        params.friction_scale[self.index_] *= 1.0 + self.severity
        params.friction_add[self.index_] += (self.coulomb, self.viscous)


@component("fault", "belt_looseness")
class BeltLooseness(JointFault):
    """Loose timing belt: pretension / (1 + severity) and a dead band ±`backlash` rad.

    Less pretension lowers the torque at which the slack span unloads (the stiffness halves
    beyond it) and the pulley-bearing preload (its friction scales with the tension); the
    slack belt's excess length and the unseated teeth leave a dead band, crossed with an impact
    where the torque reverses.
    """

    def __init__(
        self,
        joint: int,
        severity: float = 2.0,
        onset: float = 0.0,
        duration: float | None = None,
        backlash: float = 0.001,
    ) -> None:
        super().__init__(joint, severity, onset, duration)
        self.backlash = backlash

    def check(self, robot: Any, where: str) -> None:
        super().check(robot, where)
        if not robot.belts[self.index_]:
            belts = [i + 1 for i, b in enumerate(robot.belts) if b] or "none"
            raise ConfigError(
                f"{where}: joint {self.joint} of robot '{robot.name}' has no belt; "
                f"belt joints: {belts}"
            )
        if self.backlash < 0:
            raise ConfigError(f"{where}: backlash must be >= 0 rad")

    def apply(self, params: TwinParams) -> None:
        params.belt_tension[self.index_] /= 1.0 + self.severity
        params.backlash[self.index_] += self.backlash


@component("fault", "link_deflection")
class LinkDeflection(Fault):
    """Link deflection: link `link` (joint i -> i+1) longer by `severity` (relative), or shorter."""

    def __init__(
        self,
        link: int,
        severity: float = 0.05,
        onset: float = 0.0,
        duration: float | None = None,
        shorten: bool = False,
    ) -> None:
        super().__init__(severity, onset, duration)
        self.link = link
        self.shorten = shorten

    def check(self, robot: Any, where: str) -> None:
        super().check(robot, where)
        robot.check_joint(self.link, where, what="link")
        if self.shorten and self.severity >= 1:
            raise ConfigError(f"{where}: a shortening link deflection must have severity < 1")

    def component(self) -> str:
        return f"L{self.link}"

    def apply(self, params: TwinParams) -> None:
        sign = -1.0 if self.shorten else 1.0
        params.length_scale[self.link - 1] *= 1.0 + sign * self.severity


@component("fault", "payload")
class Payload(Fault):
    """Payload change: `severity` kg added as a point mass at the tool point."""

    def component(self) -> str:
        return "P"

    def apply(self, params: TwinParams) -> None:
        params.payload += self.severity


@component("fault", "servo_offset")
class ServoOffset(JointFault):
    """Servo fault: the joint's position setpoint is off by `severity` degrees (20 ms ramp)."""

    where = "control"

    def setpoint(self, t: np.ndarray, n: int) -> np.ndarray:
        out = np.zeros((len(t), n))
        ramp = np.clip((t - self.onset) / 0.02, 0.0, 1.0) * (t < self.end)
        out[:, self.index_] = math.radians(self.severity) * ramp
        return out


@component("fault", "collision")
class Collision(JointFault):
    """Collision impulse: a half-sine torque pulse of `severity` N·m on the link of `joint`."""

    where = "control"

    def __init__(
        self, joint: int, severity: float = 20.0, onset: float = 1.0, duration: float | None = 0.05
    ) -> None:
        super().__init__(joint, severity, onset, duration)

    def check(self, robot: Any, where: str) -> None:
        super().check(robot, where)
        if self.duration is None:
            raise ConfigError(f"{where}: a collision needs a finite duration (s), e.g. 0.05")

    def component(self) -> str:
        return "C"

    def disturbance(self, t: np.ndarray, n: int) -> np.ndarray:
        out = np.zeros((len(t), n))
        phase = (t - self.onset) / self.duration
        out[:, self.index_] = self.severity * np.sin(np.pi * phase) * self.active(t)
        return out


class EncoderFault(JointFault):
    """Base of encoder faults on channel ``q_fb_<joint>``."""

    where = "sensor"

    def component(self) -> str:
        return f"S:q_fb_{self.joint}"

    def boundaries(self) -> list[float]:
        return []

    def corrupt(
        self, channels: dict[str, np.ndarray], t: np.ndarray, rngs: list[np.random.Generator]
    ) -> None:
        name = f"q_fb_{self.joint}"
        if name in channels:
            mask = self.active(t)
            channels[name][:, mask] = self._corrupt(channels[name][:, mask], t[mask], rngs)

    def _corrupt(self, values: np.ndarray, t: np.ndarray, rngs: list) -> np.ndarray:
        raise NotImplementedError


@component("fault", "encoder_bias")
class EncoderBias(EncoderFault):
    """Encoder bias: the measured angle is off by `severity` degrees."""

    def _corrupt(self, values: np.ndarray, t: np.ndarray, rngs: list) -> np.ndarray:
        return values + math.radians(self.severity)


@component("fault", "encoder_drift")
class EncoderDrift(EncoderFault):
    """Encoder drift: the measured angle drifts by `severity` degrees per second from onset."""

    def _corrupt(self, values: np.ndarray, t: np.ndarray, rngs: list) -> np.ndarray:
        return values + math.radians(self.severity) * (t - self.onset)


@component("fault", "encoder_stuck")
class EncoderStuck(EncoderFault):
    """Stuck encoder: the measured angle holds its value at onset (severity unused)."""

    def _corrupt(self, values: np.ndarray, t: np.ndarray, rngs: list) -> np.ndarray:
        return np.repeat(values[:, :1], values.shape[1], axis=1) if values.size else values


@component("fault", "encoder_noise")
class EncoderNoise(EncoderFault):
    """Noisy encoder: white noise of `severity` degrees RMS added to the measured angle."""

    def _corrupt(self, values: np.ndarray, t: np.ndarray, rngs: list) -> np.ndarray:
        sigma = math.radians(self.severity)
        return values + np.stack([rng.normal(0.0, sigma, values.shape[1]) for rng in rngs])


def build_faults(cfg: Mapping[str, Any] | None, robot: Any) -> list[Fault]:
    """Fault objects of the `fault` config node (``faults: [{name: ..., ...}]``), checked."""
    if cfg is None:
        return []
    cfg = plain(cfg)
    items = plain(cfg.get("faults", [])) if isinstance(cfg, Mapping) else None
    if not isinstance(items, list):
        raise ConfigError(
            "fault.faults must be a list of {name: <fault>, ...}; use fault=none for none"
        )
    faults = []
    for k, item in enumerate(items):
        where = f"fault.faults[{k}]"
        if not isinstance(item, Mapping):
            raise ConfigError(
                f"{where} must be a mapping {{name: <fault>, joint: ..., severity: ...}}"
            )
        fault = create_from_config("fault", item, where)
        fault.check(robot, where)
        faults.append(fault)
    return faults


def describe(faults: list[Fault]) -> str:
    """Label of a fault list: ``friction+belt_looseness`` or ``none``."""
    return "+".join(getattr(f, "registered_name", type(f).__name__) for f in faults) or "none"
