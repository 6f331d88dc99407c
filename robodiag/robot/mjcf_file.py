"""Read the serial hinge chain of an MJCF file into joint dicts of the robot description."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.robot.description import inertia_values, rpy_of


def _mat(quat: np.ndarray) -> np.ndarray:
    import mujoco

    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, quat)
    return out.reshape(3, 3)


def mjcf_chain(path: Path, cfg: Mapping[str, Any]) -> tuple[list[dict[str, Any]], np.ndarray]:
    """Joint dicts and tool point of the MJCF model at `path` (compiled by MuJoCo).

    Each moving body has one hinge; its joint frame is the body frame moved to the hinge.
    Armature becomes ``motor_inertia`` (gear 1), frictionloss/damping the joint friction. The
    tool point is site ``robot.tool_site`` on the last body, else ``robot.tool`` in its frame.
    """
    import mujoco

    try:
        m = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        first = (str(exc).strip().splitlines() or ["compile error"])[0]
        raise ConfigError(f"robot.file '{path}' is not a valid MJCF model ({first})") from None
    joints: list[dict[str, Any]] = []
    pending: np.ndarray = np.eye(4)  # transform since the last joint frame
    body = 0
    while True:
        kids = [b for b in range(1, m.nbody) if m.body_parentid[b] == body]
        if len(kids) > 1:
            raise ConfigError(f"robot.file '{path}': body {body} branches; only serial chains")
        if not kids:
            break
        body = kids[0]
        local = np.eye(4)
        local[:3, :3] = _mat(m.body_quat[body])
        local[:3, 3] = m.body_pos[body]
        pending = pending @ local
        name = m.body(body).name or f"body {body}"
        if m.body_jntnum[body] == 0:
            if m.body_mass[body] > 0:
                raise ConfigError(
                    f"robot.file '{path}': body '{name}' has mass but no joint; merge it into "
                    "its parent body"
                )
            continue
        jnt = m.body_jntadr[body]
        if m.body_jntnum[body] > 1 or m.jnt_type[jnt] != mujoco.mjtJoint.mjJNT_HINGE:
            raise ConfigError(f"robot.file '{path}': body '{name}' must have exactly one hinge")
        shift = np.eye(4)
        shift[:3, 3] = m.jnt_pos[jnt]
        frame = pending @ shift
        irot = _mat(m.body_iquat[body])
        full = irot @ np.diag(m.body_inertia[body]) @ irot.T
        dof = m.jnt_dofadr[jnt]
        limits = np.degrees(m.jnt_range[jnt]).tolist() if m.jnt_limited[jnt] else [-180.0, 180.0]
        joints.append(
            {
                "name": m.joint(jnt).name or f"j{len(joints) + 1}",
                "offset": frame[:3, 3].tolist(),
                "rpy": rpy_of(frame[:3, :3]),
                "axis": m.jnt_axis[jnt].tolist(),
                "mass": float(m.body_mass[body]),
                "com": (m.body_ipos[body] - m.jnt_pos[jnt]).tolist(),
                "inertia": inertia_values(full),
                "limits_deg": limits,
                "motor_inertia": float(m.dof_armature[dof]),
                "friction": {
                    "coulomb": float(m.dof_frictionloss[dof]),
                    "viscous": float(m.dof_damping[dof]),
                },
            }
        )
        pending = np.linalg.inv(shift)
    if not joints:
        raise ConfigError(f"robot.file '{path}' has no hinge joints")
    tool = pending[:3, 3] + pending[:3, :3] @ np.asarray(cfg.get("tool", [0, 0, 0]), dtype=float)
    site = cfg.get("tool_site")
    if site:
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, str(site))
        if sid < 0 or m.site_bodyid[sid] != body:
            raise ConfigError(f"robot.file '{path}': no site '{site}' on the last body")
        tool = pending[:3, :3] @ m.site_pos[sid] + pending[:3, 3]
    return joints, tool
