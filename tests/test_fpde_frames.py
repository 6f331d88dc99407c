"""FPDE's own kinematics and dynamics (entry-wise programs) equal the robot model's."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
from omegaconf import OmegaConf
from robodiag_fpde.frames import chain_constants, inverse_dynamics, program, trig
from robodiag_fpde.tape import Tape, add, mul, sub
from robodiag_fpde.variables import ChainPass, ee_trajectory, jacobian, link_bases

from robodiag.robot import kinematics
from robodiag.robot.description import ChainSpec, JointSpec
from robodiag.robot.model import RobotModel, load_robot
from robodiag.testing import config_file


@functools.cache
def shipped(name: str) -> RobotModel:
    return load_robot(OmegaConf.load(config_file("robot", name)).robot)


def tilted_chain() -> ChainSpec:
    """Four joints about skew axes with fixed rotations between them and a tool payload: no
    entry of its frames is structurally zero."""
    rng = np.random.default_rng(11)
    joints = []
    for i in range(4):
        axis = rng.normal(size=3)
        inertia = np.diag(rng.uniform(0.01, 0.05, 3))
        joints.append(JointSpec(
            name=f"j{i}", offset=rng.normal(scale=0.3, size=3), rpy=rng.uniform(-1, 1, 3),
            axis=axis / np.linalg.norm(axis), mass=float(rng.uniform(0.5, 2.0)),
            com=rng.normal(scale=0.1, size=3), inertia=inertia, limits=(-3.0, 3.0),
            repeatability=0.01, gear_ratio=50.0, motor_inertia=2e-5))
    return ChainSpec(name="tilted", joints=tuple(joints), tool=np.array([0.1, -0.05, 0.2]),
                     gravity=np.array([0.3, -1.2, -9.7]), payload=0.4)


def chains() -> list[tuple[str, ChainSpec]]:
    return [("beagle2", shipped("beagle2").chain), ("delta_drv90l", shipped("delta_drv90l").chain),
            ("tilted", tilted_chain())]


def motion(n: int, shape: tuple[int, ...], seed: int = 3) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    return tuple(rng.uniform(-3.5, 3.5, size=shape + (n,)) for _ in range(3))


@pytest.mark.parametrize(("name", "chain"), chains())
def test_chain_pass_equals_the_robot_model(name: str, chain: ChainSpec) -> None:
    q, qd, _ = motion(chain.n, (4, 60))
    fk = ChainPass(chain, q)
    assert np.allclose(fk.tool, kinematics.ee_position(chain, q), rtol=0, atol=1e-12)
    assert np.allclose(fk.velocity(qd), kinematics.ee_velocity(chain, q, qd), rtol=0, atol=1e-12)
    # the Jacobian's columns move the tool point as the joints do (central differences)
    step = 1e-6
    for i in range(chain.n):
        dq = np.zeros(chain.n)
        dq[i] = step
        moved = kinematics.ee_position(chain, q + dq) - kinematics.ee_position(chain, q - dq)
        assert np.allclose(fk.jacobian()[..., i], moved / (2 * step), atol=1e-8)
    # the per-link bases: the tool point is affine in the link lengths
    lengths = np.linalg.norm([j.offset for j in chain.joints[1:]] + [chain.tool], axis=1)
    dpos, dvel = fk.bases(qd)
    assert dvel is not None
    for i in range(chain.n):
        longer = lengths.copy()
        longer[i] += 1.0
        assert np.allclose(dpos[..., i, :], kinematics.ee_position(chain, q, longer)
                           - kinematics.ee_position(chain, q, lengths), atol=1e-12)
        assert np.allclose(dvel[..., i, :], kinematics.ee_velocity(chain, q, qd, longer)
                           - kinematics.ee_velocity(chain, q, qd, lengths), atol=1e-12)


@pytest.mark.parametrize(("name", "chain"), chains())
def test_taken_samples_equal_a_pass_of_those_samples(name: str, chain: ChainSpec) -> None:
    q, qd, _ = motion(chain.n, (3, 80), seed=5)
    fk = ChainPass(chain, q)
    rows = (np.array([[0], [2]]), np.array([[4, 9, 70], [1, 1, 3]]))
    part, alone = fk.take(rows), ChainPass(chain, q[rows])
    assert part.lead == (2, 3)
    assert np.array_equal(part.tool, alone.tool)
    assert np.array_equal(fk.tool_of(rows), alone.tool)
    assert np.array_equal(part.velocity(qd[rows]), alone.velocity(qd[rows]))
    assert np.array_equal(part.jacobian(), alone.jacobian())
    assert np.array_equal(part.bases(qd[rows])[1], alone.bases(qd[rows])[1])


def test_fpde_kinematics_of_a_robot_without_a_chain_use_its_own_methods() -> None:
    robot = shipped("beagle2")

    class Planar:  # the Kinematics protocol alone
        n_joints, link_lengths, repeatability = 3, robot.link_lengths, robot.repeatability
        ee_position = staticmethod(robot.ee_position)
        ee_velocity = staticmethod(robot.ee_velocity)

    q, qd, _ = motion(3, (50,))
    for fn in (lambda r: ee_trajectory(r, q, qd, ("x", "y")),
               lambda r: link_bases(r, q, qd, ("x", "y")),
               lambda r: (jacobian(r, q, ("x", "y")),)):
        for mine, theirs in zip(fn(robot), fn(Planar()), strict=True):
            assert np.allclose(mine, theirs, atol=1e-7)


@pytest.mark.parametrize(("name", "chain"), chains())
@pytest.mark.parametrize("armature", [True, False])
def test_inverse_dynamics_equals_the_robot_model(name: str, chain: ChainSpec,
                                                armature: bool) -> None:
    q, qd, qdd = motion(chain.n, (500,), seed=7)
    expected = kinematics.rnea(chain, q, qd, qdd, armature=armature)
    rows = [np.ascontiguousarray(x.T) for x in (q, qd, qdd)]
    found = inverse_dynamics(chain, *rows, armature=armature).T
    assert np.allclose(found, expected, rtol=1e-12, atol=1e-11 * np.abs(expected).max())


def test_payload_enters_the_dynamics() -> None:
    chain = shipped("beagle2").chain
    heavy = dataclasses.replace(chain, payload=0.8)
    q, qd, qdd = (np.ascontiguousarray(x.T) for x in motion(3, (200,)))
    assert not np.allclose(inverse_dynamics(chain, q, qd, qdd), inverse_dynamics(heavy, q, qd, qdd))
    assert np.allclose(inverse_dynamics(heavy, q, qd, qdd).T,
                       kinematics.rnea(heavy, q.T, qd.T, qdd.T), atol=1e-12)


def test_a_planar_chain_records_fewer_operations_than_a_tilted_one() -> None:
    def per_joint(chain: ChainSpec) -> float:
        constants = chain_constants(chain)
        return len(program(constants, "jacobian").steps) / len(constants.joints)

    assert per_joint(shipped("beagle2").chain) < 0.5 * per_joint(tilted_chain())


def test_sines_and_versines_from_the_half_angle_tangent() -> None:
    q = np.concatenate([np.linspace(-4 * np.pi, 4 * np.pi, 20001),
                        [0.0, -0.0, np.pi, -np.pi, np.pi / 2, 1e-12, 7.5]])[None]
    angles = trig(q)
    assert np.allclose(angles[0], np.sin(q[0]), rtol=0, atol=4.5e-16)
    assert np.allclose(angles[1], 1.0 - np.cos(q[0]), rtol=0, atol=9e-16)
    assert angles[1, -2] > 0  # small angles keep their versine (1 - cos would give 0)
    with np.errstate(invalid="ignore"):  # as numpy's sine of infinity
        assert np.isnan(trig(np.array([[np.nan, np.inf]]))).all()


def test_tape_folds_constants_and_replays_what_is_left() -> None:
    tape = Tape(2)
    x, y = tape.symbols()
    out = [add(mul(x, 1.0), mul(y, 0.0)),  # x
           sub(mul(2.0, 3.0), 0.0),  # a constant: 6
           add(mul(x, y), mul(x, -2.0)),  # x y - 2 x
           mul(y, y)]  # recorded, never read
    program = tape.program(out[:3])
    assert len(program.steps) == 3  # x*y, x*-2 and their sum; y*y is left out
    a, b = np.array([1.0, 2.0, -3.0]), np.array([0.5, 4.0, 2.0])
    first, constant, third = program.run([a, b])
    assert first is a and constant == 6.0
    assert np.array_equal(third, a * b - 2.0 * a)
    with pytest.raises(ValueError, match="takes 2 inputs"):
        program.run([a])


def test_tape_carries_signs_into_differences() -> None:
    tape = Tape(2)
    x, y = tape.symbols()
    minus_x = mul(x, -1.0)  # no operation: a sign
    out = [add(1.0, minus_x),  # 1 - x
           add(minus_x, mul(y, -3.0)),  # -(x + 3 y)
           sub(minus_x, minus_x),  # -x - (-x)
           minus_x]  # a negated output is materialised
    program = tape.program(out)
    names = [step[0].__name__ for step in program.steps]
    assert names.count("multiply") == 1  # 3 y; no product by -1
    a, b = np.array([1.0, 2.0, -3.0]), np.array([0.5, 4.0, 2.0])
    one_minus, sum_, zero, negative = program.run([a, b])
    assert np.array_equal(one_minus, 1.0 - a)
    assert np.array_equal(sum_, -(a + 3.0 * b))
    assert np.array_equal(zero, np.zeros(3))
    assert np.array_equal(negative, -a)
