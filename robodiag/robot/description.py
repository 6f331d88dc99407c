"""Robot description: a serial chain parsed from the `robot` config node (YAML chain or URDF).

One description feeds both the Pinocchio model and the MuJoCo model, so every
geometric and inertial number lives here, in link (output) units:

- ``offset`` / ``rpy``: placement of joint i's frame in joint i-1's frame (joint 1: in the base).
- ``axis``: joint axis in its own frame. ``tool``: tool point in the last joint's frame.
- ``mass``, ``com`` (default: middle of the next offset), ``inertia`` about the com in the joint
  frame ``[ixx, iyy, izz, ixy, ixz, iyz]`` (default: a solid cylinder of ``radius`` along the
  segment to the next joint).
- transmission: ``gear_ratio``, ``motor_inertia`` (motor side) -> armature ``N² J_m`` (link side);
  optional ``belt`` {stiffness N·m/rad, damping N·m·s/rad, slack_torque N·m, bearing_friction
  N·m} between motor and link (twin only).
- ``friction`` {coulomb N·m, viscous N·m·s/rad}, ``limits_deg``, ``repeatability_deg``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from robodiag.errors import ConfigError

if TYPE_CHECKING:  # the XML parser is imported by the URDF reader that uses it
    import xml.etree.ElementTree as ET


@dataclass(frozen=True)
class Belt:
    """Elastic transmission between motor (rotor) and link: a timing belt, link units.

    `stiffness` and `damping` hold while both spans are taut; beyond `slack_torque` (twice the
    pretension times the pulley radius; None: never) the slack span unloads and only the tight
    one carries the load, so the stiffness halves. `bearing_friction` is the Coulomb friction
    of the pulley bearings at the nominal pretension (it scales with the tension).
    """

    stiffness: float
    damping: float
    slack_torque: float | None = None
    bearing_friction: float = 0.0


@dataclass(frozen=True)
class JointSpec:
    """One revolute joint and the link it carries (link units)."""

    name: str
    offset: np.ndarray
    rpy: np.ndarray
    axis: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # (3, 3) about the com, joint frame
    limits: tuple[float, float]  # rad
    repeatability: float  # rad
    gear_ratio: float = 1.0
    motor_inertia: float = 0.0
    coulomb: float = 0.0
    viscous: float = 0.0
    torque_limit: float | None = None
    belt: Belt | None = None

    @property
    def armature(self) -> float:
        """Reflected rotor inertia on the link side, N² J_m."""
        return self.gear_ratio**2 * self.motor_inertia


@dataclass(frozen=True)
class ChainSpec:
    """A serial chain of revolute joints with a tool point."""

    name: str
    joints: tuple[JointSpec, ...]
    tool: np.ndarray
    gravity: np.ndarray
    planar: bool = False
    payload: float = 0.0  # point mass at the tool, kg
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.joints)


#: Top-level keys of the `robot` config node.
ROBOT_KEYS = {
    "name",
    "unit",  # the asset id (robot.schema.check_unit); no part of the model
    "planar",
    "gravity",
    "tool",
    "payload",
    "joints",
    "file",
    "tool_link",
    "base_dir",
    "joint_properties",
    "controller",
    "links",
    "base",
    "tool_site",
    "channels",  # data-only robots: channel names and classes, no kinematic description
    "classes",
}


def _vec(value: Any, size: int, where: str) -> np.ndarray:
    try:
        arr = np.asarray(list(value), dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{where} must be a list of {size} numbers, got {value!r}") from None
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where} must be a list of {size} finite numbers, got {value!r}")
    return arr


def _num(value: Any, where: str, minimum: float | None = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where} must be a finite number, got {value!r}")
    if minimum is not None and value < minimum:
        raise ConfigError(f"{where} must be >= {minimum}, got {value}")
    return float(value)


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrix of roll-pitch-yaw angles (URDF convention, R = Rz Ry Rx)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def cylinder_inertia(mass: float, segment: np.ndarray, radius: float) -> np.ndarray:
    """Inertia about the centre of a solid cylinder of `radius` spanning `segment`."""
    length = float(np.linalg.norm(segment))
    axial = 0.5 * mass * radius**2
    transverse = mass * (3 * radius**2 + length**2) / 12.0
    if length < 1e-12:
        return np.eye(3) * axial
    u = segment / length
    return transverse * np.eye(3) + (axial - transverse) * np.outer(u, u)


#: Smallest link mass and principal moment of inertia of a moving link: 1 mg and 1e-12 kg·m²
#: (1 mg at 1 mm), the values the twin itself uses for its stand-in massless rotor bodies.
#: Nothing that carries a joint is lighter (a 1 mm³ steel chip weighs 8 mg); below them the
#: joint-space mass matrix loses the link in rounding and MuJoCo refuses eigenvalues < 1e-15.
MIN_LINK_MASS = 1e-6
MIN_PRINCIPAL_MOMENT = 1e-12


def check_inertia(inertia: np.ndarray, where: str) -> None:
    """ConfigError unless `inertia` is a physical rigid-body inertia: symmetric, principal
    moments >= MIN_PRINCIPAL_MOMENT (positive definite), and each moment at most the sum of
    the other two (triangle inequality; equality is a flat plate)."""
    moments = np.linalg.eigvalsh(inertia)
    if not np.all(np.isfinite(moments)) or moments[0] < MIN_PRINCIPAL_MOMENT:
        raise ConfigError(
            f"{where}: principal moments of inertia {_g(moments)} kg·m² are not all >= "
            f"{MIN_PRINCIPAL_MOMENT:g} (zero, negative or rank-deficient inertia); give the "
            "link's inertia about its centre of mass"
        )
    if moments[2] > (moments[0] + moments[1]) * (1 + 1e-9):
        raise ConfigError(
            f"{where}: principal moments {_g(moments)} kg·m² break the triangle inequality "
            f"({moments[2]:.4g} > {moments[0]:.4g} + {moments[1]:.4g}); no rigid body has them"
        )


def _g(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"


def _inertia_matrix(values: np.ndarray) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def inertia_values(matrix: np.ndarray) -> list[float]:
    """``[ixx, iyy, izz, ixy, ixz, iyz]`` of a symmetric (3, 3) inertia (inverse of the above)."""
    return [float(matrix[i, j]) for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]


def _joint(raw: Mapping[str, Any], index: int, next_offset: np.ndarray) -> JointSpec:
    where = f"robot.joints[{index}]"
    raw = {k: v for k, v in raw.items() if v is not None}  # null = default (schema-filled)
    known = {
        "name",
        "offset",
        "rpy",
        "axis",
        "mass",
        "com",
        "inertia",
        "radius",
        "limits_deg",
        "repeatability_deg",
        "gear_ratio",
        "motor_inertia",
        "friction",
        "belt",
        "torque_limit",
    }
    unknown = set(raw) - known
    if unknown:
        raise ConfigError(
            f"unknown key(s) {sorted(unknown)} in {where}; allowed: {', '.join(sorted(known))}"
        )
    axis = _vec(raw.get("axis", [0, 0, 1]), 3, f"{where}.axis")
    if np.linalg.norm(axis) < 1e-9:
        raise ConfigError(f"{where}.axis must be a non-zero vector")
    mass = _num(raw.get("mass", 0.0), f"{where}.mass")
    if 0 < mass < MIN_LINK_MASS:
        raise ConfigError(
            f"{where}.mass is {mass:g} kg, below the {MIN_LINK_MASS:g} kg (1 mg) of any real "
            "link; give its mass in kg (or 0 for a kinematics-only description)"
        )
    com = raw.get("com")
    com = next_offset / 2.0 if com is None else _vec(com, 3, f"{where}.com")
    if raw.get("inertia") is not None:
        inertia = _inertia_matrix(_vec(raw["inertia"], 6, f"{where}.inertia"))
        if mass > 0 or np.any(inertia != 0):
            check_inertia(inertia, f"{where}.inertia")
    else:
        radius = _num(raw.get("radius", 0.02), f"{where}.radius")
        inertia = cylinder_inertia(mass, next_offset, radius)
        if mass > 0:
            check_inertia(inertia, f"{where} (solid cylinder of radius {radius:g} m)")
    limits = raw.get("limits_deg", [-180.0, 180.0])
    lo, hi = _vec(limits, 2, f"{where}.limits_deg")
    if lo >= hi:
        raise ConfigError(f"{where}.limits_deg must be [lower, upper] with lower < upper")
    friction = raw.get("friction") or {}
    belt = raw.get("belt")
    if belt is not None:
        belt = Belt(
            stiffness=_num(belt.get("stiffness"), f"{where}.belt.stiffness", 1e-9),
            damping=_num(belt.get("damping", 0.0), f"{where}.belt.damping"),
            slack_torque=None if belt.get("slack_torque") is None else _num(
                belt.get("slack_torque"), f"{where}.belt.slack_torque", 1e-9),
            bearing_friction=_num(belt.get("bearing_friction", Belt.bearing_friction),
                                  f"{where}.belt.bearing_friction"),
        )
    gear = _num(raw.get("gear_ratio", 1.0), f"{where}.gear_ratio", 1e-9)
    motor_inertia = _num(raw.get("motor_inertia", 0.0), f"{where}.motor_inertia")
    if belt is not None and gear**2 * motor_inertia <= 0:
        raise ConfigError(f"{where}: a belt needs motor_inertia > 0 (the rotor's inertia)")
    torque_limit = raw.get("torque_limit")
    return JointSpec(
        name=str(raw.get("name", f"j{index + 1}")),
        offset=_vec(raw.get("offset", [0, 0, 0]), 3, f"{where}.offset"),
        rpy=_vec(raw.get("rpy", [0, 0, 0]), 3, f"{where}.rpy"),
        axis=axis / np.linalg.norm(axis),
        mass=mass,
        com=com,
        inertia=inertia,
        limits=(math.radians(lo), math.radians(hi)),
        repeatability=math.radians(
            _num(raw.get("repeatability_deg", 0.0), f"{where}.repeatability_deg")
        ),
        gear_ratio=gear,
        motor_inertia=motor_inertia,
        coulomb=_num(friction.get("coulomb", 0.0), f"{where}.friction.coulomb"),
        viscous=_num(friction.get("viscous", 0.0), f"{where}.friction.viscous"),
        torque_limit=None
        if torque_limit is None
        else _num(torque_limit, f"{where}.torque_limit", 1e-9),
        belt=belt,
    )


def parse_chain(cfg: Mapping[str, Any]) -> ChainSpec:
    """ChainSpec from a plain `robot` mapping (joints list, or `file:` naming a URDF)."""
    if not isinstance(cfg, Mapping):
        raise ConfigError("robot must be a mapping with 'name' and 'joints' (or 'file')")
    cfg = {k: v for k, v in cfg.items() if v is not None}  # null = default (schema-filled)
    name = str(cfg.get("name", "robot"))
    from robodiag.registry import robot_sections

    allowed = ROBOT_KEYS | set(robot_sections())  # sections plugins read (e.g. a simulator's)
    unknown = set(cfg) - allowed
    if unknown:
        raise ConfigError(
            f"unknown key(s) {sorted(unknown)} in robot '{name}'; allowed: "
            f"{', '.join(sorted(allowed))}"
        )
    if cfg.get("file"):
        suffix = Path(str(cfg["file"])).suffix.lower()
        joints_raw, tool = _mjcf_chain(cfg) if suffix == ".xml" else _urdf_chain(cfg)
    elif cfg.get("links") is not None:
        joints_raw, tool = _planar_links(cfg)
    else:
        joints_raw = cfg.get("joints")  # type: ignore[assignment]
        if not joints_raw:
            raise ConfigError(
                f"robot '{name}' has no kinematic description (no robot.joints or robot.file: "
                "a data-only robot); this stage needs a robot model, run data-driven stages on "
                "it or give robot.joints / robot.file"
            )
        tool = _vec(cfg.get("tool", [0, 0, 0]), 3, "robot.tool")
    overrides = cfg.get("joint_properties") or {}
    joints = []
    for i, raw in enumerate(joints_raw):
        raw = {**dict(raw), **dict(overrides.get(raw.get("name", ""), {}))}
        nxt = joints_raw[i + 1].get("offset", [0, 0, 0]) if i + 1 < len(joints_raw) else tool
        try:
            joints.append(_joint(raw, i, np.asarray(nxt, dtype=float)))
        except ConfigError as exc:
            if not cfg.get("file"):
                raise
            # read from a URDF/MJCF file: name the file and its joint as well
            raise ConfigError(f"robot.file '{cfg['file']}', joint '{raw.get('name')}': {exc}"
                              ) from None
    gravity = _vec(cfg.get("gravity", [0, 0, -9.81]), 3, "robot.gravity")
    return ChainSpec(
        name=name,
        joints=tuple(joints),
        tool=np.asarray(tool, dtype=float),
        gravity=gravity,
        planar=bool(cfg.get("planar", False)),
        payload=_num(cfg.get("payload", 0.0), "robot.payload"),
    )


def robot_file(cfg: Mapping[str, Any]) -> Path:
    """The existing description file named by ``robot.file`` (relative to ``base_dir``)."""
    path = Path(str(cfg["file"])).expanduser()
    if not path.is_absolute() and cfg.get("base_dir"):
        path = Path(str(cfg["base_dir"])) / path
    if path.exists() and not path.is_file():
        raise ConfigError(f"robot.file '{path}' is not a regular file (a device, FIFO or "
                          "folder); give the path of a URDF or MJCF file")
    if not path.is_file():
        raise ConfigError(
            f"robot.file '{path}' does not exist; give an existing URDF or MJCF path "
            "(absolute, or relative to the working directory)"
        )
    return path


def _planar_links(cfg: Mapping[str, Any]) -> tuple[list[dict[str, Any]], np.ndarray]:
    """Joint dicts of a planar arm given as ``links: [{length, mass, ...joint keys}]``.

    Joint i sits at the end of link i-1 (joint 1 at ``base``), axes along z, links along x.
    """
    links = cfg["links"]
    if not isinstance(links, (list, tuple)) or not links:
        raise ConfigError("robot.links must be a non-empty list of {length: m, mass: kg, ...}")
    joints = []
    previous = _vec(cfg.get("base", [0.0, 0.0, 0.0]), 3, "robot.base")
    for i, link in enumerate(links):
        link = dict(link)
        length = _num(link.pop("length", None), f"robot.links[{i}].length", 1e-9)
        joints.append({"offset": previous.tolist(), "axis": [0, 0, 1], **link})
        previous = np.array([length, 0.0, 0.0])
    return joints, previous


def _mjcf_chain(cfg: Mapping[str, Any]) -> tuple[list[dict[str, Any]], np.ndarray]:
    from robodiag.robot.mjcf_file import mjcf_chain

    return mjcf_chain(robot_file(cfg), cfg)


def _floats(el: ET.Element | None, attr: str, default: str, where: str) -> list[float]:
    """The numbers of attribute `attr` of `el` (or `default`); ConfigError naming `where`."""
    text = el.get(attr) if el is not None else None
    size = len(default.split())
    try:
        values = [float(v) for v in (text or default).split()]
    except ValueError:
        values = []
    if len(values) != size or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{where}: {attr}=\"{text}\" must be {size} finite number(s)")
    return values


def _urdf_link(joint: ET.Element, tag: str, path: Path) -> str:
    el = joint.find(tag)
    if el is None or not el.get("link"):
        raise ConfigError(
            f"robot.file '{path}': joint '{joint.get('name')}' has no <{tag} link=\"...\"/>; "
            "every URDF joint names its parent and child link"
        )
    return str(el.get("link"))


def _urdf_chain(cfg: Mapping[str, Any]) -> tuple[list[dict[str, Any]], np.ndarray]:
    """Joint dicts of the serial revolute chain of a URDF file (fixed joints are merged)."""
    path = robot_file(cfg)
    if path.suffix.lower() != ".urdf":
        raise ConfigError(
            f"robot.file '{path}': give a URDF (.urdf) or MJCF (.xml) file, not '{path.suffix}'"
        )
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ConfigError(f"robot.file '{path}' is not valid XML ({exc})") from None
    links = {link.get("name"): link for link in root.findall("link")}
    children: dict[str, list[ET.Element]] = {}
    for joint in root.findall("joint"):
        children.setdefault(_urdf_link(joint, "parent", path), []).append(joint)
    child_links = {_urdf_link(j, "child", path) for j in root.findall("joint")}
    undeclared = sorted((child_links | set(children)) - set(links))
    if undeclared:
        raise ConfigError(f"robot.file '{path}': joints name undeclared link(s) {undeclared}; "
                          "add a <link name=...> for each")
    roots = [name for name in links if name not in child_links]
    if len(roots) != 1:
        raise ConfigError(f"robot.file '{path}': expected one root link, found {roots}")
    tool_link = cfg.get("tool_link")
    joints: list[dict[str, Any]] = []
    pending = np.eye(4)  # fixed transforms since the last revolute joint
    link = roots[0]
    while True:
        kids = children.get(link, [])  # type: ignore[arg-type]
        if len(kids) > 1:
            raise ConfigError(f"robot.file '{path}': link '{link}' branches; only serial chains")
        if not kids or link == tool_link:
            break
        joint = kids[0]
        where = f"robot.file '{path}', joint '{joint.get('name')}'"
        origin = joint.find("origin")
        xyz = _floats(origin, "xyz", "0 0 0", f"{where} <origin>")
        rpy = _floats(origin, "rpy", "0 0 0", f"{where} <origin>")
        local = np.eye(4)
        local[:3, :3] = rpy_matrix(np.asarray(rpy))
        local[:3, 3] = xyz
        pending = pending @ local
        link = _urdf_link(joint, "child", path)
        jtype = joint.get("type")
        if jtype == "fixed":
            continue
        if jtype not in ("revolute", "continuous"):
            raise ConfigError(f"robot.file '{path}': joint type '{jtype}' is not supported")
        axis_el = joint.find("axis")
        limit = joint.find("limit")
        lims = [-180.0, 180.0]
        if limit is not None and jtype == "revolute":
            lims = [
                math.degrees(_floats(limit, "lower", f"{-math.pi!r}", f"{where} <limit>")[0]),
                math.degrees(_floats(limit, "upper", f"{math.pi!r}", f"{where} <limit>")[0]),
            ]
        inertial = links[link].find("inertial")
        entry: dict[str, Any] = {
            "name": joint.get("name"),
            "offset": pending[:3, 3].tolist(),
            "rpy": rpy_of(pending[:3, :3]),
            "axis": _floats(axis_el, "xyz", "1 0 0", f"{where} <axis>"),
            "limits_deg": lims,
        }
        if inertial is not None:
            entry.update(_urdf_inertial(inertial, f"robot.file '{path}', link '{link}'"))
        joints.append(entry)
        pending = np.eye(4)
    if not joints:
        raise ConfigError(f"robot.file '{path}' has no revolute joints")
    tool = pending[:3, 3] + pending[:3, :3] @ np.asarray(cfg.get("tool", [0, 0, 0]), dtype=float)
    return joints, tool


def rpy_of(rot: np.ndarray) -> list[float]:
    pitch = math.asin(max(-1.0, min(1.0, -rot[2, 0])))
    roll = math.atan2(rot[2, 1], rot[2, 2])
    yaw = math.atan2(rot[1, 0], rot[0, 0])
    return [roll, pitch, yaw]


def _urdf_inertial(inertial: ET.Element, where: str) -> dict[str, Any]:
    origin = inertial.find("origin")
    xyz = np.asarray(_floats(origin, "xyz", "0 0 0", f"{where} <inertial><origin>"))
    rpy = np.asarray(_floats(origin, "rpy", "0 0 0", f"{where} <inertial><origin>"))
    mass_el = inertial.find("mass")
    if mass_el is None or mass_el.get("value") is None:
        raise ConfigError(f"{where}: <inertial> needs <mass value=\"kg\"/>")
    mass = _floats(mass_el, "value", "0", f"{where} <mass>")[0]
    el = inertial.find("inertia")
    keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    local = _inertia_matrix(
        np.asarray([_floats(el, k, "0", f"{where} <inertia>")[0] for k in keys])
    )
    rot = rpy_matrix(rpy)
    full = rot @ local @ rot.T
    return {
        "mass": mass,
        "com": xyz.tolist(),
        "inertia": inertia_values(full),
    }
