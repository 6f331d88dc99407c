"""Structured-config schemas of the core's groups: the robot description and its task.

``robot`` and ``task`` nodes merged onto these dataclasses (`OmegaConf.structured`) get their
key names and types checked before anything runs; the parsing code (`description`, `motion`)
checks values and cross-references. The plugins' groups have their own schemas, declared with
`robodiag.registry.config_group`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

from robodiag.errors import ConfigError

#: A unit (asset) id: a plain name, usable as a file name and an MLflow tag value.
UNIT_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")


@dataclass
class FrictionSchema:
    coulomb: float = 0.0  # N·m
    viscous: float = 0.0  # N·m·s/rad


@dataclass
class BeltSchema:
    stiffness: float = 1000.0  # N·m/rad, link side
    damping: float = 0.0  # N·m·s/rad
    slack_torque: float | None = None  # N·m: the slack span unloads beyond it (null: never)
    bearing_friction: float = 0.0  # N·m Coulomb of the pulley bearings at nominal tension


@dataclass
class JointSchema:
    name: str | None = None
    offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: list[float] | None = None
    axis: list[float] = field(default_factory=lambda: [0.0, 0.0, 1.0])
    mass: float = 0.0
    com: list[float] | None = None
    inertia: list[float] | None = None
    radius: float | None = None
    limits_deg: list[float] = field(default_factory=lambda: [-180.0, 180.0])
    repeatability_deg: float = 0.0
    gear_ratio: float = 1.0
    motor_inertia: float = 0.0
    friction: FrictionSchema = field(default_factory=FrictionSchema)
    torque_limit: float | None = None
    belt: BeltSchema | None = None


@dataclass
class ControllerSchema:
    bandwidth_hz: Any = 5.0  # one value or one per joint
    damping_ratio: float = 1.0
    feedforward: str = "inverse_dynamics"  # inverse_dynamics | gravity | none
    kp: list[float] | None = None
    kd: list[float] | None = None


@dataclass
class RobotSchema:
    name: str = "robot"
    # the asset id of one robot of this type (its baseline and health history are its own);
    # null: the type's single robot
    unit: str | None = None
    planar: bool = False
    gravity: list[float] = field(default_factory=lambda: [0.0, 0.0, -9.81])
    tool: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    payload: float = 0.0
    joints: list[JointSchema] | None = None
    links: list[Any] | None = None  # planar shorthand: [{length, mass, ...joint keys}]
    base: list[float] | None = None
    file: str | None = None  # URDF (.urdf) or MJCF (.xml)
    base_dir: str | None = None
    tool_link: str | None = None
    tool_site: str | None = None
    joint_properties: dict[str, Any] | None = None
    controller: ControllerSchema = field(default_factory=ControllerSchema)
    # data-only robots (no joints/file): the channels its logs give and its classes
    channels: list[str] | None = None
    classes: list[str] | None = None


@dataclass
class TaskSchema:
    name: str = "task"
    type: str = "joint_waypoints"  # joint_waypoints | cartesian_waypoints | joint_sweep
    sample_time: float = 0.001
    samples: int | None = None
    start_dwell: float = 0.0
    move_times: list[float] | None = None
    dwell: float = 0.0
    waypoints_deg: list[Any] | None = None  # rows of joint angles, deg
    waypoints: list[Any] | None = None  # rows of [x, y, phi_deg]
    elbow: str = "up"
    joints: list[int] | None = None
    home_deg: list[float] | None = None
    amplitude_deg: float | None = None
    speed_deg_s: float | None = None
    ramp: float = 0.1
    settle: float = 0.2


def check_unit(unit: Any) -> None:
    """ConfigError unless `unit` (``robot.unit``) is None or a plain name: letters, digits,
    ``-``, ``_``, ``.``, at most 64 characters, not starting with ``.``, ``-`` or ``_``."""
    if unit is None:
        return
    if not isinstance(unit, str) or not UNIT_NAME.fullmatch(unit):
        shown = repr(unit)[:80]
        raise ConfigError(f"robot.unit={shown} is not a plain unit name: use letters, digits, "
                          "'-', '_' and '.' (at most 64, starting with a letter or digit), "
                          "e.g. robot.unit=cell3-arm07")


SCHEMAS = {
    "robot": RobotSchema,
    "task": TaskSchema,
}


def robot_schema() -> type:
    """RobotSchema plus the sections plugins declare (`robodiag.registry.robot_section`)."""
    from dataclasses import make_dataclass

    from robodiag.registry import robot_sections

    extra = [(name, schema, field(default_factory=schema))
             for name, schema in sorted(robot_sections().items())]
    return make_dataclass("RobotConfig", extra, bases=(RobotSchema,)) if extra else RobotSchema


def core_schemas() -> dict[str, type]:
    """The schema of each of the core's groups, the robot's with the plugins' sections."""
    return {**SCHEMAS, "robot": robot_schema()}
