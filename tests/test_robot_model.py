"""Robot model: one description -> numpy, Pinocchio and MuJoCo models that agree."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from robodiag.errors import ConfigError
from robodiag.robot import load_robot

CONF = Path(__file__).resolve().parents[1] / "conf"
ROBOTS = ["beagle2", "delta_drv90l"]


def robot_cfg(name: str):
    return OmegaConf.load(CONF / "robot" / f"{name}.yaml").robot


def random_states(n: int, count: int = 1000, seed: int = 0):
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(-np.pi, np.pi, (count, n)),
        rng.normal(0.0, 2.0, (count, n)),
        rng.normal(0.0, 5.0, (count, n)),
    )


@pytest.mark.parametrize("name", ROBOTS)
def test_inverse_dynamics_pinocchio_mujoco_numpy_agree(name: str) -> None:
    import mujoco
    import pinocchio as pin

    robot = load_robot(robot_cfg(name))
    q, qd, qdd = random_states(robot.n_joints)
    tau = robot.rnea(q, qd, qdd)
    model, data = robot.pinocchio()
    tau_pin = np.array([pin.rnea(model, data, q[i], qd[i], qdd[i]) for i in range(len(q))])
    m = robot.mujoco()  # the rigid chain: the twin's rotors and belts are excluded
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SPRING | mujoco.mjtDisableBit.mjDSBL_DAMPER
    d = mujoco.MjData(m)
    tau_mj = np.zeros_like(tau)
    for i in range(len(q)):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[i], qd[i], qdd[i]
        mujoco.mj_inverse(m, d)
        tau_mj[i] = d.qfrc_inverse
    scale = np.abs(tau_pin).max()
    assert scale > 1.0  # the states are not trivial
    assert np.abs(tau_mj - tau_pin).max() < 1e-8
    assert np.abs(tau - tau_pin).max() < 1e-8


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_equals_pinocchio_crba(name: str) -> None:
    """The joint-space inertia the controller gains and the twin's friction slope use."""
    import pinocchio as pin

    robot = load_robot(robot_cfg(name))
    q = random_states(robot.n_joints, count=50)[0]
    for armature in (True, False):
        model, data = robot.pinocchio(armature=armature)
        ref = np.stack([pin.crba(model, data, row) for row in q])
        ref = np.triu(ref) + np.swapaxes(np.triu(ref, 1), -1, -2)  # crba fills the upper half
        mass = robot.mass_matrix(q, armature=armature)
        assert np.abs(mass - ref).max() < 1e-9 * np.abs(ref).max()
    armature = np.broadcast_to(np.diag(robot.armature), mass.shape)
    np.testing.assert_allclose(robot.mass_matrix(q) - mass, armature, atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_forward_kinematics_agree(name: str) -> None:
    import mujoco
    import pinocchio as pin

    robot = load_robot(robot_cfg(name))
    q, qd, _ = random_states(robot.n_joints, seed=1)
    ee = robot.ee_position(q)
    model, data = robot.pinocchio()
    fid = model.getFrameId("tool")
    m = robot.mujoco()
    d = mujoco.MjData(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tool")
    ee_pin, ee_mj = np.zeros_like(ee), np.zeros_like(ee)
    for i in range(len(q)):
        pin.framesForwardKinematics(model, data, q[i])
        ee_pin[i] = data.oMf[fid].translation
        d.qpos[:] = q[i]
        mujoco.mj_kinematics(m, d)
        ee_mj[i] = d.site_xpos[site]
    assert np.abs(ee - ee_pin).max() < 1e-9
    assert np.abs(ee - ee_mj).max() < 1e-9
    # velocity: the Jacobian product equals the derivative of the position along qd
    h = 1e-6
    numeric = (robot.ee_position(q + h * qd) - robot.ee_position(q - h * qd)) / (2 * h)
    assert np.abs(robot.ee_velocity(q, qd) - numeric).max() < 1e-6


def test_beagle2_stated_assumptions() -> None:
    robot = load_robot(robot_cfg("beagle2"))
    assert robot.n_joints == 3 and robot.planar
    assert robot.link_lengths.sum() == pytest.approx(1.0)
    assert sum(j.mass for j in robot.chain.joints) == pytest.approx(2.4)
    np.testing.assert_allclose(robot.gravity, [0, -3.71, 0])
    np.testing.assert_allclose(np.degrees(robot.repeatability), [1.10422, 0.637987, 0.756872])
    # stretched out along x, the tool is 1 m from the base
    np.testing.assert_allclose(robot.ee_position(np.zeros(3)), [1.0, 0, 0], atol=1e-12)


def test_delta_geometry_matches_design() -> None:
    robot = load_robot(robot_cfg("delta_drv90l"))
    offsets = [j.offset for j in robot.chain.joints]
    np.testing.assert_allclose(offsets[0], [0, 0, 0.226])
    np.testing.assert_allclose(offsets[1], [0.025, 0, 0.148])
    np.testing.assert_allclose(offsets[3], [0.145, 0, 0.04])
    assert robot.belts == [False, False, False, False, True, True]
    assert np.all(robot.armature > 0)


def test_lengths_override_and_with_parameters() -> None:
    robot = load_robot(robot_cfg("beagle2"))
    q = np.array([[0.3, -0.4, 0.2]])
    longer = robot.link_lengths * np.array([1.0, 1.1, 1.0])
    variant = robot.with_parameters(length_scale=[1.0, 1.1, 1.0])
    np.testing.assert_allclose(robot.ee_position(q, longer), variant.ee_position(q), atol=1e-12)
    assert not np.allclose(robot.ee_position(q), variant.ee_position(q))
    heavy = robot.with_parameters(mass_scale=1.5)
    zeros = np.zeros_like(q)
    g0, g1 = robot.rnea(q, zeros, zeros), heavy.rnea(q, zeros, zeros)
    np.testing.assert_allclose(g1, 1.5 * g0, rtol=1e-12)  # gravity torque scales with mass
    # the twin sees the same perturbed model
    assert heavy.mjcf() != robot.mjcf()


def test_payload_is_a_tool_point_mass_in_every_model() -> None:
    import mujoco

    robot = load_robot(robot_cfg("delta_drv90l")).with_parameters(payload=2.0)
    q, qd, qdd = random_states(6, count=50, seed=3)
    tau = robot.rnea(q, qd, qdd)
    m = robot.mujoco()
    d = mujoco.MjData(m)
    for i in range(len(q)):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[i], qd[i], qdd[i]
        mujoco.mj_inverse(m, d)
        assert np.abs(d.qfrc_inverse - tau[i]).max() < 1e-8


URDF = """<robot name="two">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.2 0 0"/><mass value="1.5"/>
    <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.15 0 0"/><mass value="0.7"/>
    <inertia ixx="0.004" iyy="0.006" izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0.4 0 0" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <joint name="flange" type="fixed"><parent link="b"/><child link="tool"/>
    <origin xyz="0.3 0 0"/></joint>
</robot>"""


def test_urdf_description_gives_the_same_models(tmp_path: Path) -> None:
    import mujoco
    import pinocchio as pin

    path = tmp_path / "two.urdf"
    path.write_text(URDF)
    robot = load_robot({"name": "two", "file": str(path), "gravity": [0, 0, -9.81]})
    assert robot.n_joints == 2
    np.testing.assert_allclose(robot.link_lengths, [0.4, 0.3])
    np.testing.assert_allclose(np.degrees(robot.limits[0]), np.degrees([-2, 2]))
    q, qd, qdd = random_states(2, count=100, seed=4)
    # Pinocchio's own URDF parser agrees with our description of the file
    ref = pin.buildModelFromUrdf(str(path))
    ref.gravity = pin.Motion(np.array([0, 0, -9.81, 0, 0, 0]))
    rd = ref.createData()
    tau_ref = np.array([pin.rnea(ref, rd, q[i], qd[i], qdd[i]) for i in range(len(q))])
    np.testing.assert_allclose(robot.rnea(q, qd, qdd), tau_ref, atol=1e-9)
    m = robot.mujoco()
    d = mujoco.MjData(m)
    d.qpos[:] = q[0]
    mujoco.mj_kinematics(m, d)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tool")
    np.testing.assert_allclose(d.site_xpos[site], robot.ee_position(q[0]), atol=1e-12)


def test_unknown_robot_file_is_one_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_robot({"name": "x", "file": str(tmp_path / "missing.urdf")})
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot")
    with pytest.raises(ConfigError, match="not valid XML"):
        load_robot({"name": "x", "file": str(bad)})


def test_bad_joint_description_is_a_config_error() -> None:
    cfg = OmegaConf.to_container(robot_cfg("beagle2"))
    cfg["joints"][1]["masss"] = 1.0
    with pytest.raises(ConfigError, match=r"unknown key\(s\) \['masss'\] in robot.joints\[1\]"):
        load_robot(cfg)
    cfg = OmegaConf.to_container(robot_cfg("beagle2"))
    cfg["joints"][0]["mass"] = -1.0
    with pytest.raises(ConfigError, match="mass must be >= 0"):
        load_robot(cfg)
    robot = load_robot(robot_cfg("beagle2"))
    with pytest.raises(ConfigError, match="joint 4 does not exist"):
        robot.check_joint(4, "fault.faults[0]")


MJCF = """<mujoco model="three">
  <compiler angle="degree"/>
  <worldbody>
    <body name="a" pos="0 0 0.2" euler="0 0 30">
      <joint name="j1" type="hinge" axis="0 0 1" armature="0.05" damping="0.3" range="-90 90"/>
      <inertial pos="0.1 0 0.05" mass="2.0" diaginertia="0.02 0.03 0.04" euler="10 0 0"/>
      <body name="b" pos="0.3 0 0.1" euler="90 0 0">
        <joint name="j2" type="hinge" axis="0 1 0" pos="0 0 0.05"/>
        <inertial pos="0.2 0 0" mass="1.2" diaginertia="0.004 0.02 0.02"/>
        <body name="c" pos="0.4 0 0">
          <joint name="j3" type="hinge" axis="1 0 0"/>
          <inertial pos="0.05 0.01 0" mass="0.5" diaginertia="0.001 0.002 0.002"/>
          <site name="tip" pos="0.12 0.02 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


def test_mjcf_file_description_gives_the_same_models(tmp_path: Path) -> None:
    import mujoco

    path = tmp_path / "three.xml"
    path.write_text(MJCF)
    robot = load_robot({"name": "three", "file": str(path), "tool_site": "tip"})
    assert robot.n_joints == 3
    np.testing.assert_allclose(np.degrees(robot.limits[0]), [-90, 90])
    assert robot.chain.joints[0].viscous == pytest.approx(0.3)
    original = mujoco.MjModel.from_xml_path(str(path))
    off = mujoco.mjtDisableBit
    original.opt.disableflags |= off.mjDSBL_DAMPER | off.mjDSBL_CONSTRAINT  # no limit forces
    ours = robot.mujoco()
    q, qd, qdd = random_states(3, count=200, seed=5)
    tau = robot.rnea(q, qd, qdd)
    site = mujoco.mj_name2id(original, mujoco.mjtObj.mjOBJ_SITE, "tip")
    for i in range(len(q)):
        for model in (original, ours):
            d = mujoco.MjData(model)
            d.qpos[:], d.qvel[:], d.qacc[:] = q[i], qd[i], qdd[i]
            mujoco.mj_inverse(model, d)
            assert np.abs(d.qfrc_inverse - tau[i]).max() < 1e-8
        d = mujoco.MjData(original)
        d.qpos[:] = q[i]
        mujoco.mj_kinematics(original, d)
        np.testing.assert_allclose(robot.ee_position(q[i]), d.site_xpos[site], atol=1e-12)


def test_planar_links_shorthand_equals_the_joint_form() -> None:
    full = OmegaConf.to_container(robot_cfg("beagle2"))
    lengths = [0.40, 0.35, 0.25]
    links = []
    for joint, length in zip(full["joints"], lengths, strict=True):
        link = {k: v for k, v in joint.items() if k not in ("offset", "axis")}
        links.append({"length": length, **link})
    short = {k: v for k, v in full.items() if k not in ("joints", "tool")}
    a, b = load_robot(full), load_robot({**short, "links": links})
    q, qd, qdd = random_states(3, count=50, seed=6)
    np.testing.assert_allclose(a.rnea(q, qd, qdd), b.rnea(q, qd, qdd), atol=1e-12)
    np.testing.assert_allclose(a.ee_position(q), b.ee_position(q), atol=1e-12)


def test_mjcf_attribute_values_are_escaped_as_xml_does() -> None:
    from xml.sax.saxutils import escape

    from robodiag.robot.builders import _attr

    for text in ('j1', 'a&b<c>d"e\'f', "&amp;", "x'\"<&>", 0.5):
        assert _attr(text) == escape(str(text), {'"': "&quot;", "'": "&apos;"})
