"""The digital twin's MuJoCo model: the rigid chain of the robot description plus rotors and
belts (a taut span and a slackening span each), friction, servo, disturbance and torque-ripple
actuators and the sensors the twin reads.

The core writes the rigid chain (`robodiag.robot.builders.mjcf`); everything only the twin
needs is added here through `MjcfParts`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.robot.builders import MjcfParts, mjcf, mjcf_numbers, mjcf_quat
from robodiag.robot.description import ChainSpec


@dataclass
class TwinOptions:
    """What the twin's MuJoCo model contains beyond the rigid chain.

    Attributes:
        timestep: physics step, s.
        kp, kd: servo gains per joint (link units); the servo acts on the rotor of a belt joint.
        backlash: dead band half-width per joint of the belt (rad), 0 = none.
        belt_tension: pretension factor per joint of the belt (1 = nominal): scales the
            belt's slack torque and its bearing friction.
        friction_scale: (coulomb, viscous) factors per joint.
        friction_add: (coulomb N·m, viscous N·m·s/rad) added per joint after scaling.
        coulomb_slope: per joint, the slope (N·m·s/rad) of the regularised Coulomb friction
            ``clamp(-slope * qd, -coulomb, coulomb)``, applied by an actuator on the link
            joint (no constraint solver: the twin runs with constraints disabled). 0 = MuJoCo's
            frictionloss constraint instead.
        solver, iterations: MuJoCo constraint solver (used by frictionloss only).
    """

    timestep: float = 0.0005
    kp: list[float] = field(default_factory=list)
    kd: list[float] = field(default_factory=list)
    backlash: list[float] = field(default_factory=list)
    belt_tension: list[float] = field(default_factory=list)
    friction_scale: list[tuple[float, float]] = field(default_factory=list)
    friction_add: list[tuple[float, float]] = field(default_factory=list)
    coulomb_slope: list[float] = field(default_factory=list)
    solver: str = "Newton"
    iterations: int = 2


def _friction(chain: ChainSpec, opt: TwinOptions) -> list[tuple[float, float]]:
    """(coulomb, viscous) of each joint in the twin: the joint's own Coulomb plus its belt's
    bearing friction at the belt's tension, scaled by ``friction_scale``, plus
    ``friction_add``."""
    n = chain.n
    scale = opt.friction_scale or [(1.0, 1.0)] * n
    add = opt.friction_add or [(0.0, 0.0)] * n
    tension = opt.belt_tension or [1.0] * n
    out = []
    for i, j in enumerate(chain.joints):
        coulomb = j.coulomb + (j.belt.bearing_friction * tension[i] if j.belt else 0.0)
        out.append((coulomb * scale[i][0] + add[i][0], j.viscous * scale[i][1] + add[i][1]))
    return out


def belt_springs(joint: Any, tension: float) -> tuple[float, float | None]:
    """(stiffness of the always-taut span part, force limit of the slackening part) of a belt.

    Without a slack torque the whole stiffness is one linear spring (limit None). With one,
    half the stiffness is the span that stays taut and half the span that unloads: a spring
    saturated at half the slack torque, which scales with the tension.
    """
    belt = joint.belt
    if belt.slack_torque is None:
        return belt.stiffness, None
    return 0.5 * belt.stiffness, 0.5 * belt.slack_torque * tension


def span_joints(chain: ChainSpec) -> list[int]:
    """Indices of the joints whose belt has a slackening span (a tendon actuator of its own,
    which takes no control): belts with a slack torque."""
    return [i for i, j in enumerate(chain.joints) if j.belt and j.belt.slack_torque is not None]


def belt_torque(stretch: np.ndarray, joint: Any, tension: float, band: float) -> np.ndarray:
    """Static torque of a belt at tendon stretch (rotor − link, rad): dead band, two spans."""
    k_taut, limit = belt_springs(joint, tension)
    stretch = np.asarray(stretch, dtype=float)
    engaged = np.sign(stretch) * np.maximum(np.abs(stretch) - band, 0.0)
    torque = k_taut * engaged
    if limit is not None:
        torque = torque + np.clip(k_taut * stretch, -limit, limit)
    return torque


def twin_parts(chain: ChainSpec, opt: TwinOptions) -> MjcfParts:
    """The twin's additions to the rigid chain's MJCF."""
    belts = [j.belt is not None for j in chain.joints]
    friction = _friction(chain, opt)
    smooth = bool(opt.coulomb_slope)
    parts = MjcfParts(timestep=opt.timestep, solver=opt.solver, iterations=opt.iterations,
                      flags='constraint="disable"' if smooth else "")
    for i, joint in enumerate(chain.joints):
        if belts[i]:
            pos, quat = mjcf_numbers(joint.offset), mjcf_quat(joint.rpy)
            parts.before_link[i] = [
                f'<body name="rotor{i + 1}" pos="{pos}" quat="{quat}">',
                f'  <joint name="rotor{i + 1}" type="hinge" axis="{mjcf_numbers(joint.axis)}" '
                f'armature="{joint.armature:.17g}"/>',
                '  <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-12 1e-12 1e-12"/>',
                "</body>",
            ]
            parts.armature_elsewhere.add(i)
        coulomb, viscous = friction[i]
        attrs = f' damping="{viscous:.17g}"'
        if not smooth:
            attrs += f' frictionloss="{coulomb:.17g}"'
        parts.joint_attrs[i] = attrs
    parts.sections = _sections(chain, opt, belts)
    return parts


def set_friction(model: Any, chain: ChainSpec, opt: TwinOptions) -> None:
    """Write the friction of `opt` into `model`, a compiled `twin_mjcf` of `chain` with
    regularised Coulomb friction (``coulomb_slope``) that differs from `opt` at most in
    ``friction_scale`` and ``friction_add``: the joints' damping and the friction actuators'
    force ranges, the same numbers the MJCF text would give (nothing else in the compiled
    model depends on them)."""
    import mujoco

    if not opt.coulomb_slope:
        raise ValueError("set_friction needs a model with regularised Coulomb friction")
    joint, actuator = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR
    for i, (coulomb, viscous) in enumerate(_friction(chain, opt)):
        dof = model.jnt_dofadr[mujoco.mj_name2id(model, joint, f"j{i + 1}")]
        model.dof_damping[dof] = viscous
        coulomb = max(coulomb, 1e-12)
        model.actuator_forcerange[mujoco.mj_name2id(model, actuator, f"friction{i + 1}")] = (
            -coulomb, coulomb)


def twin_mjcf(robot: Any, opt: TwinOptions) -> str:
    """MJCF text of the twin of `robot` (a RobotModel)."""
    if len(opt.kp) != robot.n_joints or len(opt.kd) != robot.n_joints:
        raise ConfigError(f"robot '{robot.name}': the twin needs kp and kd for every joint")
    return mjcf(robot.chain, twin_parts(robot.chain, opt))


def _sections(chain: ChainSpec, opt: TwinOptions, belts: list[bool]) -> list[str]:
    """Tendons (belts), actuators (servos, disturbances, smooth Coulomb friction, torque ripple,
    then the belts' slackening spans, which take no control), sensors."""
    n = chain.n
    tension = opt.belt_tension or [1.0] * n
    backlash = opt.backlash or [0.0] * n
    lines = ["  <tendon>"]
    spans = []  # (joint index, stiffness, damping, force limit) of slackening spans
    for i, joint in enumerate(chain.joints):
        if belts[i]:
            belt = joint.belt
            assert belt is not None  # belts[i]: the joint has a belt
            band = backlash[i]
            k_taut, limit = belt_springs(joint, tension[i])
            share = 1.0 if limit is None else 0.5
            if limit is not None:
                spans.append((i, k_taut, share * belt.damping, limit))
            lines.append(
                f'    <fixed name="belt{i + 1}" stiffness="{k_taut:.17g}" '
                f'damping="{share * belt.damping:.17g}" '
                f'springlength="{-band:.17g} {band:.17g}">'
            )
            lines.append(f'      <joint joint="rotor{i + 1}" coef="1"/>')
            lines.append(f'      <joint joint="j{i + 1}" coef="-1"/>')
            lines.append("    </fixed>")
    lines.append("  </tendon>")
    lines.append("  <actuator>")
    for i, joint in enumerate(chain.joints):
        target = f"rotor{i + 1}" if belts[i] else f"j{i + 1}"
        kp, kd = opt.kp[i], opt.kd[i]
        force = ""
        if joint.torque_limit is not None:
            force = f' forcerange="{-joint.torque_limit:.17g} {joint.torque_limit:.17g}"'
        lines.append(
            f'    <general name="servo{i + 1}" joint="{target}" gainprm="{kp:.17g}" '
            f'biastype="affine" biasprm="0 {-kp:.17g} {-kd:.17g}"{force}/>'
        )
    for i in range(n):
        lines.append(f'    <motor name="disturb{i + 1}" joint="j{i + 1}" gear="1"/>')
    if opt.coulomb_slope:
        for i, (coulomb, _) in enumerate(_friction(chain, opt)):
            coulomb = max(coulomb, 1e-12)
            slope = opt.coulomb_slope[i]
            lines.append(
                f'    <general name="friction{i + 1}" joint="j{i + 1}" gainprm="0" '
                'biastype="affine" '
                f'biasprm="0 0 {-slope:.17g}" forcerange="{-coulomb:.17g} {coulomb:.17g}"/>'
            )
    for i in range(n):  # cogging / commutation ripple on the motor side
        motor = f"rotor{i + 1}" if belts[i] else f"j{i + 1}"
        lines.append(f'    <motor name="ripple{i + 1}" joint="{motor}" gear="1"/>')
    for i, k, d, limit in spans:  # after the controlled actuators (they take no control)
        lines.append(
            f'    <general name="span{i + 1}" tendon="belt{i + 1}" gainprm="0" biastype="affine" '
            f'biasprm="0 {-k:.17g} {-d:.17g}" forcerange="{-limit:.17g} {limit:.17g}"/>'
        )
    lines.append("  </actuator>")
    lines.append("  <sensor>")
    for i in range(n):
        motor = f"rotor{i + 1}" if belts[i] else f"j{i + 1}"
        lines.append(f'    <jointpos name="q_link{i + 1}" joint="j{i + 1}"/>')
        lines.append(f'    <jointvel name="qd_link{i + 1}" joint="j{i + 1}"/>')
        lines.append(f'    <jointpos name="q_motor{i + 1}" joint="{motor}"/>')
        lines.append(f'    <jointvel name="qd_motor{i + 1}" joint="{motor}"/>')
        lines.append(f'    <actuatorfrc name="tau{i + 1}" actuator="servo{i + 1}"/>')
    # no MuJoCo accelerometer: it forces mj_rnePostConstraint on every step (~40 % of the
    # step time); the sensor model differentiates ee_vel instead and rotates by tool_quat
    lines.append('    <framepos name="ee_pos" objtype="site" objname="tool"/>')
    lines.append('    <framelinvel name="ee_vel" objtype="site" objname="tool"/>')
    lines.append('    <framequat name="tool_quat" objtype="site" objname="tool"/>')
    lines.append("  </sensor>")
    return lines


#: Layout of the twin's sensordata per joint block and after it (see `_sections`).
PER_JOINT = ("q_link", "qd_link", "q_motor", "qd_motor", "tau")
TAIL = (("ee_pos", 3), ("ee_vel", 3), ("tool_quat", 4))


def sensor_slices(n: int) -> dict[str, Any]:
    """Column indices of each signal in the twin's sensordata for an n-joint chain."""
    width = len(PER_JOINT)
    out: dict[str, Any] = {name: np.arange(n) * width + k for k, name in enumerate(PER_JOINT)}
    start = n * width
    for name, size in TAIL:
        out[name] = np.arange(start, start + size)
        start += size
    return out
