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
class MjcfParts:
    """What a simulator adds to the rigid chain's MJCF (the digital twin builds its own).

    Attributes:
        timestep: physics step, s; solver, iterations: MuJoCo's constraint solver.
        flags: extra attributes of ``<flag>`` (e.g. ``constraint="disable"``).
        before_link: per joint index, MJCF lines placed just before that link's body, in the
            same parent frame (e.g. a rotor body driving the link through a tendon).
        joint_attrs: per joint index, extra attributes of its hinge ``j<i+1>``.
        armature_elsewhere: joint indices whose armature sits on another body (not on the link).
        sections: MJCF lines after ``</worldbody>`` (tendons, actuators, sensors).
    """

    timestep: float = 0.0005
    solver: str = "Newton"
    iterations: int = 2
    flags: str = ""
    before_link: dict[int, list[str]] = field(default_factory=dict)
    joint_attrs: dict[int, str] = field(default_factory=dict)
    armature_elsewhere: set[int] = field(default_factory=set)
    sections: list[str] = field(default_factory=list)


#: XML's special characters and their entities, ``&`` first (``xml.sax.saxutils.escape`` with
#: the quotes added, without importing it: it imports ``urllib.request`` and HTTP with it).
_ENTITIES = (("&", "&amp;"), (">", "&gt;"), ("<", "&lt;"), ('"', "&quot;"), ("'", "&apos;"))


def _attr(text: Any) -> str:
    """`text` escaped for a double-quoted XML attribute value (names come from config)."""
    value = str(text)
    for char, entity in _ENTITIES:
        value = value.replace(char, entity)
    return value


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


def mjcf_numbers(values: Any) -> str:
    """Numbers as MJCF attribute text (17 significant digits)."""
    return _f(values)


def mjcf_quat(rpy: np.ndarray) -> str:
    """The MJCF ``quat`` text of roll-pitch-yaw angles."""
    return _quat(rpy)


def mjcf(chain: ChainSpec, parts: MjcfParts | None = None) -> str:
    """MJCF text of the rigid chain, with what `parts` adds (a simulator's own parts)."""
    opt = parts or MjcfParts()
    n = chain.n
    flags = 'eulerdamp="disable" contact="disable" island="disable"'
    if opt.flags:
        flags += f" {opt.flags}"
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
        lines.extend(f"{indent}{line}" for line in opt.before_link.get(i, []))
        lines.append(f'{indent}<body name="link{i + 1}" pos="{pos}" quat="{quat}">')
        attrs = f'name="j{i + 1}" type="hinge" axis="{_f(joint.axis)}"'
        if i not in opt.armature_elsewhere:
            attrs += f' armature="{joint.armature:.17g}"'
        attrs += opt.joint_attrs.get(i, "")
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
    lines.extend(opt.sections)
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
