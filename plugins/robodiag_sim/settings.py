"""The sim plugin's config groups: keys, types and defaults (the one source of truth).

``acquire``, ``sensors``, ``fault`` and ``scenarios`` are merged onto these dataclasses when
Hydra composes the config, so a typo'd or mistyped key is an error naming it; the stages check
values and cross-references. ``robot.twin`` (`TwinSettings`) is the section of the robot
description only the twin reads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from robodiag.errors import ConfigError
from robodiag.robot.schema import TaskSchema
from robodiag.settings import read_settings


@dataclass
class RobotSpreadSettings:
    """Manufacturing tolerance: one draw per robot (``acquire.seed``), fixed for all its
    recordings. Relative 1-sigma spreads, except ``backlash`` (rad, belt joints).

    Reasons (``plugins/robodiag_sim/README.md``, "Variation"): cast and machined link masses
    hold about 1 %; joint friction of one gearbox type varies by about 5 % between units;
    timing-belt pretension set by hand with a tension gauge is within about 10 %; a tensioned
    belt's teeth sit in the grooves, so no dead band (0).
    """

    mass: float = 0.01
    friction: float = 0.05
    belt_tension: float = 0.1
    backlash: float = 0.0


@dataclass
class DriftSettings:
    """Slow drift over hours of operation: joint friction falls as the gearboxes warm up.

    Friction factor ``1 + friction_cold * exp(-t / time_constant_min)`` at ``t`` minutes of
    operation (lubricant viscosity falls with temperature; a gearbox levels after about three
    time constants). ``friction_cold`` 0: no drift.
    """

    friction_cold: float = 0.3
    time_constant_min: float = 30.0

    def check(self, where: str) -> None:
        """What a number >= 0 does not already make valid."""
        if not self.time_constant_min > 0:
            raise ConfigError(f"{where}.time_constant_min must be > 0 minutes")


@dataclass
class CycleVariationSettings:
    """Per cycle, beyond the sensor model's noise and quantisation (``sensors``).

    ``timing_jitter``: RMS error (s) of the logger's sample instants; a logger running in the
    controller's own servo task jitters by microseconds, a PC logger by tens (10 µs here).
    ``payload``: 1-sigma spread (kg) of the payload about ``robot.payload`` (parts of one kind
    differ by a few grams; 0 with no payload, as in paper 001's grasping task).
    """

    timing_jitter: float = 1.0e-5
    payload: float = 0.0


@dataclass
class TorqueRippleSettings:
    """Motor torque ripple (cogging and commutation ripple), periodic in the motor angle.

    Amplitude ``fraction`` of each joint's ``torque_limit`` (link side), ``periods`` per motor
    revolution (24 for a 12-slot, 8-pole motor: cogging at lcm(12, 8), commutation ripple at
    6 per electrical period), phase per robot unit. It acts on the rotor, so the encoder and
    the servo's reaction (the measured current) see it, not the current itself. 0: none.
    """

    fraction: float = 0.0
    periods: int = 24

    def check(self, where: str) -> None:
        """What a whole number >= 0 does not already make valid."""
        if self.periods < 1:
            raise ConfigError(f"{where}.periods must be a whole number >= 1 per revolution")


@dataclass
class TwinSettings:
    """``robot.twin``: physics step, the variation model and motor torque ripple of the twin.

    Per cycle, the sensors add noise and quantisation (``sensors``) and ``per_cycle`` the
    logger's timing jitter and the payload's spread.
    """

    timestep: float = 0.0005
    robot_spread: RobotSpreadSettings = field(default_factory=RobotSpreadSettings)
    drift: DriftSettings = field(default_factory=DriftSettings)
    per_cycle: CycleVariationSettings = field(default_factory=CycleVariationSettings)
    torque_ripple: TorqueRippleSettings = field(default_factory=TorqueRippleSettings)
    torque_noise: Any = 0.0  # one value or one per joint, N·m RMS


@dataclass
class SensorsSettings:
    """``sensors``: the recorded channels ({kind, noise, resolution, axes, ...} each)."""

    channels: list[Any] = field(default_factory=list)


@dataclass
class FaultSettings:
    """``fault``: the injected faults ({name: <registered fault>, joint, severity, ...})."""

    faults: list[Any] = field(default_factory=list)


@dataclass
class EvaluationSettings:
    """``acquire.evaluation``: the evaluation operations of health evaluation (paper 001).

    ``original`` healthy operations at start of life, ``current`` ones under the fault;
    ``joints`` (1-based; null: the task's own) swept one at a time by ``task`` (joint_sweep).
    ``start_min``: minutes of operation when both sets are run. The indices compare per-sample
    means with the originals' spread, so both must be taken at the same thermal state: the
    procedure runs on a robot in thermal steady state (4 h: eight warm-up time constants).
    """

    original: int = 30
    current: int = 10
    joints: list[int] | None = None
    task: TaskSchema | None = None
    start_min: float = 240.0


@dataclass
class DiagnosticSettings:
    """``acquire.diagnostic``: the diagnostic operations (paper 001 §3.2.1).

    The evaluation task's sweep of ``joints`` (null: the task's own). ``operations`` per class
    (an integer, or {class: count}) to train and evaluate the classifier; ``current`` of the
    robot under ``fault`` for diagnose. The robot config names the classes: class name ->
    fault config (e.g. ``- /fault@acquire.diagnostic.classes.normal: none``).
    """

    operations: Any = 120
    current: int = 3
    joints: list[int] | None = None
    classes: dict[str, Any] = field(default_factory=dict)


def _fleet_kinds() -> dict[str, Any]:
    return {
        "friction": {"fault": {"name": "friction", "severity": 2.0}, "joints": "all"},
        "belt_looseness": {"fault": {"name": "belt_looseness", "severity": 19.0,
                                     "backlash": 0.002},
                           "joints": "belts", "scale": ["severity", "backlash"]},
    }


def _fleet_heldout_kinds() -> dict[str, Any]:
    return {
        "encoder_bias": {"fault": {"name": "encoder_bias", "severity": 0.5}, "joints": "all"},
        "payload": {"fault": {"name": "payload", "severity": 0.5}, "joints": [2, 3, 5]},
    }


@dataclass
class FleetSettings:
    """``fleet``: training data of many twin units (stage ``sim.acquire_fleet``).

    Unit ``u`` is robot seed ``first_seed + u`` (its own manufacturing draw). Per unit and per
    joint of ``joints`` (null: the evaluation task's own) the diagnostic operation (the
    evaluation task's sweep of that one joint) runs: ``reference`` healthy commissioning
    operations at ``reference_start_min`` minutes of operation (the unit's baseline), then at
    each thermal state of ``start_min``: ``healthy`` healthy operations and ``operations`` per
    fault kind and severity. ``kinds``: name -> {fault: a fault config with its default
    severity, joints: all | belts | [list], scale: the fault keys multiplied by the severity
    factor (default [severity]), severities: optional own factors}; ``severities``: factors
    of each kind's default severity. ``heldout_kinds`` (same form, at factor 1) are simulated
    for evaluation only: fault kinds the model never trains on (its ``unknown`` check).
    ``workers``: simulation processes (one unit each at a time).
    """

    units: int = 30
    first_seed: int = 1000
    severities: list[float] = field(default_factory=lambda: [0.25, 0.5, 1.0, 2.0])
    start_min: list[float] = field(default_factory=lambda: [60.0, 240.0])
    reference: int = 3
    reference_start_min: float = 240.0
    healthy: int = 2
    operations: int = 1
    joints: list[int] | None = None
    kinds: dict[str, Any] = field(default_factory=_fleet_kinds)
    heldout_kinds: dict[str, Any] = field(default_factory=_fleet_heldout_kinds)
    workers: int = 2


@dataclass
class AcquireSettings:
    """``acquire``: how many cycles the twin simulates, and from which seed.

    Per-cycle seeds are derived from ``seed``, per artifact stream (another seed gives
    held-out cycles of another robot: ``seed`` also draws the robot's manufacturing spread).
    The reference starts at ``start_min`` minutes of operation and the cycles under ``fault``
    follow it without a break (drift, ``robot.twin.drift``); the diagnostic operations start
    at ``start_min`` too, the evaluation operations at ``evaluation.start_min`` (240).
    ``path``: load a Recording NPZ instead of simulating. Robot configs override ``cycles`` /
    ``reference_cycles``.
    """

    cycles: int = 4  # cycles simulated under ``fault`` (recordings)
    reference_cycles: int = 30  # healthy reference cycles simulated first (reference)
    seed: int = 0  # also the robot: its manufacturing draw (robot.twin.robot_spread)
    start_min: float = 60.0  # minutes of operation at the first reference cycle (warm robot)
    path: str | None = None  # a Recording NPZ loaded instead of simulating
    max_memory_gb: float | None = None  # null: half of the memory available at the start
    evaluation: EvaluationSettings = field(default_factory=EvaluationSettings)
    diagnostic: DiagnosticSettings = field(default_factory=DiagnosticSettings)


@dataclass
class ScenarioSettings:
    """``scenarios``: seeded random fault scenarios for +stage=evaluate (stage sim.scenarios).

    ``mix``: relative weights of the scenario kinds; onsets are seconds into the task.
    """

    count: int = 240
    seed: int = 7
    onset_min: float = 0.3
    onset_max: float = 4.2
    mix: dict[str, float] = field(default_factory=lambda: {
        "healthy": 0.2, "joint": 0.2, "link": 0.15, "sensor": 0.15, "multiple": 0.15,
        "simultaneous": 0.15,
    })


def twin_settings(robot_cfg: Any) -> TwinSettings:
    """``robot.twin`` of the robot config node as typed settings (its sections unchecked
    beyond their types: `robodiag_sim.variation.Variation.from_config` checks their values)."""
    from robodiag_sim.config import plain

    return read_settings(plain((robot_cfg or {}).get("twin")), TwinSettings, "robot.twin")
