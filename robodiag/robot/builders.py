"""Build the Pinocchio model and the MuJoCo MJCF of a ChainSpec (the same numbers in both)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robodiag.robot.description import ChainSpec, inertia_values, rpy_matrix


def pinocchio_model(chain: ChainSpec, armature: bool = True) -> tuple[Any, Any]:
    """Rigid-body Pinocchio (model, data) with gravity, armature and a ``tool`` frame."""
    import pinocchio as pin

    model = pin.Model()
    model.name = chain.name
    parent = 0
    parent_frame = 0
    for joint in chain.joints:
        placement = pin.SE3(rpy_matrix(joint.rpy), np.asarray(joint.offset, dtype=float))
        jid = model.addJoint(
            parent, pin.JointModelRevoluteUnaligned(joint.axis), placement, joint.name
        )
        model.appendBodyToJoint(
            jid, pin.Inertia(joint.mass, joint.com, joint.inertia), pin.SE3.Identity()
        )
        parent_frame = model.addJointFrame(jid, parent_frame)
        parent_frame = model.addBodyFrame(
            f"{joint.name}_body", jid, pin.SE3.Identity(), parent_frame
        )
        parent = jid
    if chain.payload > 0:
        model.appendBodyToJoint(
            parent, pin.Inertia(chain.payload, chain.tool, np.zeros((3, 3))), pin.SE3.Identity()
        )
    model.addFrame(
        pin.Frame(
            "tool", parent, parent_frame, pin.SE3(np.eye(3), chain.tool), pin.FrameType.OP_FRAME
        )
    )
    model.gravity = pin.Motion(np.concatenate([chain.gravity, np.zeros(3)]))
    if armature:
        model.armature = np.array([j.armature for j in chain.joints])
    return model, model.createData()


@dataclass
class TwinOptions:
    """What the MuJoCo model contains beyond the rigid chain.

    Attributes:
        twin: add the twin's parts (rotors + belts, friction, servo and disturbance actuators,
            sensors). False gives the rigid chain only (for the model-agreement checks).
        timestep: physics step, s.
        kp, kd: servo gains per joint (link units); the servo acts on the rotor of a belt joint.
        backlash: dead band half-width per joint of the belt (rad), 0 = none.
        belt_scale: stiffness factor per joint of the belt.
        friction_scale: (coulomb, viscous) factors per joint.
        friction_add: (coulomb N·m, viscous N·m·s/rad) added per joint after scaling.
        coulomb_slope: per joint, the slope (N·m·s/rad) of the regularised Coulomb friction
            ``clamp(-slope * qd, -coulomb, coulomb)``, applied by an actuator on the link
            joint (no constraint solver: the twin runs with constraints disabled). 0 = MuJoCo's
            frictionloss constraint instead.
        solver, iterations: MuJoCo constraint solver (used by frictionloss only).
    """

    twin: bool = True
    timestep: float = 0.0005
    kp: list[float] = field(default_factory=list)
    kd: list[float] = field(default_factory=list)
    backlash: list[float] = field(default_factory=list)
    belt_scale: list[float] = field(default_factory=list)
    friction_scale: list[tuple[float, float]] = field(default_factory=list)
    friction_add: list[tuple[float, float]] = field(default_factory=list)
    coulomb_slope: list[float] = field(default_factory=list)
    solver: str = "Newton"
    iterations: int = 2


def _attr(text: Any) -> str:
    """`text` escaped for a double-quoted XML attribute value (names come from config)."""
    from xml.sax.saxutils import escape

    return escape(str(text), {'"': "&quot;", "'": "&apos;"})


def _f(values: Any) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(values))


def _quat(rpy: np.ndarray) -> str:
    rot = rpy_matrix(rpy)
    w = np.sqrt(max(0.0, 1.0 + np.trace(rot))) / 2.0
    if w > 1e-6:
        x = (rot[2, 1] - rot[1, 2]) / (4 * w)
        y = (rot[0, 2] - rot[2, 0]) / (4 * w)
        z = (rot[1, 0] - rot[0, 1]) / (4 * w)
    else:  # 180° rotations
        import mujoco

        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rot.ravel())
        return _f(quat)
    return _f([w, x, y, z])


def _friction(chain: ChainSpec, opt: TwinOptions) -> list[tuple[float, float]]:
    """(coulomb, viscous) of each joint in the twin: scaled by ``friction_scale``, plus
    ``friction_add``."""
    n = chain.n
    scale = opt.friction_scale or [(1.0, 1.0)] * n
    add = opt.friction_add or [(0.0, 0.0)] * n
    return [
        (j.coulomb * scale[i][0] + add[i][0], j.viscous * scale[i][1] + add[i][1])
        for i, j in enumerate(chain.joints)
    ]


def mjcf(chain: ChainSpec, options: TwinOptions | None = None) -> str:
    """MJCF text of the chain; with ``options.twin`` also rotors, belts, servos and sensors."""
    opt = options or TwinOptions(twin=False)
    n = chain.n
    belts = [opt.twin and j.belt is not None for j in chain.joints]
    friction = _friction(chain, opt)
    smooth = opt.twin and bool(opt.coulomb_slope)
    flags = 'eulerdamp="disable" contact="disable" island="disable"'
    if smooth:
        flags += ' constraint="disable"'
    lines = [
        f'<mujoco model="{_attr(chain.name)}">',
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        f'  <option timestep="{opt.timestep:.17g}" gravity="{_f(chain.gravity)}" '
        f'integrator="Euler" solver="{_attr(opt.solver)}" iterations="{int(opt.iterations)}">',
        f"    <flag {flags}/>",
        "  </option>",
        "  <worldbody>",
    ]
    indent = "    "
    closers = []
    for i, joint in enumerate(chain.joints):
        pos, quat = _f(joint.offset), _quat(joint.rpy)
        if belts[i]:
            lines.append(f'{indent}<body name="rotor{i + 1}" pos="{pos}" quat="{quat}">')
            lines.append(
                f'{indent}  <joint name="rotor{i + 1}" type="hinge" axis="{_f(joint.axis)}" '
                f'armature="{joint.armature:.17g}"/>'
            )
            lines.append(
                f'{indent}  <inertial pos="0 0 0" mass="1e-6" diaginertia="1e-12 1e-12 1e-12"/>'
            )
            lines.append(f"{indent}</body>")
        lines.append(f'{indent}<body name="link{i + 1}" pos="{pos}" quat="{quat}">')
        attrs = f'name="j{i + 1}" type="hinge" axis="{_f(joint.axis)}"'
        if not belts[i]:
            attrs += f' armature="{joint.armature:.17g}"'
        if opt.twin:
            coulomb, viscous = friction[i]
            attrs += f' damping="{viscous:.17g}"'
            if not smooth:
                attrs += f' frictionloss="{coulomb:.17g}"'
        lines.append(f"{indent}  <joint {attrs}/>")
        mass, com, inertia = joint.mass, joint.com, joint.inertia
        if i == n - 1 and chain.payload > 0:
            mass, com, inertia = _merge_point_mass(mass, com, inertia, chain.payload, chain.tool)
        lines.append(
            f'{indent}  <inertial pos="{_f(com)}" mass="{max(mass, 1e-9):.17g}" '
            f'fullinertia="{_f(inertia_values(inertia))}"/>'
        )
        nxt = chain.joints[i + 1].offset if i + 1 < n else chain.tool
        if np.linalg.norm(nxt) > 1e-9:
            lines.append(
                f'{indent}  <geom type="capsule" fromto="0 0 0 {_f(nxt)}" size="0.02" '
                'contype="0" conaffinity="0" mass="0"/>'
            )
        if i == n - 1:
            lines.append(f'{indent}  <site name="tool" pos="{_f(chain.tool)}"/>')
        indent += "  "
        closers.append(indent[:-2] + "</body>")
    lines.extend(reversed(closers))
    lines.append("  </worldbody>")
    if opt.twin:
        lines.extend(_twin_sections(chain, opt, belts))
    lines.append("</mujoco>")
    return "\n".join(lines)


def _merge_point_mass(
    mass: float, com: np.ndarray, inertia: np.ndarray, pm: float, at: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray]:
    total = mass + pm
    c = (mass * com + pm * at) / total

    def shift(m: float, r: np.ndarray) -> np.ndarray:
        return m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))

    return total, c, inertia + shift(mass, com - c) + shift(pm, at - c)


def _twin_sections(chain: ChainSpec, opt: TwinOptions, belts: list[bool]) -> list[str]:
    n = chain.n
    scale = opt.belt_scale or [1.0] * n
    backlash = opt.backlash or [0.0] * n
    lines = ["  <tendon>"]
    for i, joint in enumerate(chain.joints):
        if belts[i]:
            band = backlash[i]
            lines.append(
                f'    <fixed name="belt{i + 1}" stiffness="{joint.belt.stiffness * scale[i]:.17g}" '
                f'damping="{joint.belt.damping:.17g}" springlength="{-band:.17g} {band:.17g}">'
            )
            lines.append(f'      <joint joint="rotor{i + 1}" coef="1"/>')
            lines.append(f'      <joint joint="j{i + 1}" coef="-1"/>')
            lines.append("    </fixed>")
    lines.append("  </tendon>")
    lines.append("  <actuator>")
    for i, joint in enumerate(chain.joints):
        target = f"rotor{i + 1}" if belts[i] else f"j{i + 1}"
        kp, kd = opt.kp[i], opt.kd[i]
        limit = ""
        if joint.torque_limit is not None:
            limit = f' forcerange="{-joint.torque_limit:.17g} {joint.torque_limit:.17g}"'
        lines.append(
            f'    <general name="servo{i + 1}" joint="{target}" gainprm="{kp:.17g}" '
            f'biastype="affine" biasprm="0 {-kp:.17g} {-kd:.17g}"{limit}/>'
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


#: Layout of the twin's sensordata per joint block and after it (see `_twin_sections`).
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
