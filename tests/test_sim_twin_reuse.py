"""What the twin computes once and reuses equals what it would compute afresh, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf
from robodiag_sim.acquire import build_twin, simulate_recording
from robodiag_sim.faults import EncoderBias, Fault, TwinParams
from robodiag_sim.mjcf_twin import twin_mjcf

from robodiag.robot import kinematics
from robodiag.testing import config_file


def load(group: str, name: str):
    node = OmegaConf.load(config_file(group, name))
    return node.robot if group == "robot" else node


@pytest.fixture(scope="module")
def beagle():
    return build_twin(load("robot", "beagle2"), load("task", "beagle2_deploy"))


def model_arrays(model) -> dict[str, bytes]:
    return {k: v.tobytes() for k in dir(model) if not k.startswith("_")
            and isinstance(v := getattr(model, k), np.ndarray)}


def test_mass_matrix_is_the_per_column_rnea_bit_for_bit(beagle) -> None:
    robot = beagle.robot
    n = robot.n_joints
    q = np.random.default_rng(0).standard_normal((2, 5, n))
    for armature in (True, False):
        cols = [kinematics.rnea(robot.chain, q, np.zeros_like(q),
                                np.broadcast_to(np.eye(n)[k], q.shape), np.zeros(3), armature)
                for k in range(n)]
        assert robot.mass_matrix(q, armature).tobytes() == np.stack(cols, -1).tobytes()


def test_a_reused_model_with_new_friction_is_the_compiled_one(beagle) -> None:
    """Cycles that differ in friction only get one compiled model with their friction written
    in; every array of it equals the model its own MJCF text compiles to."""
    import mujoco

    n = beagle.robot.n_joints
    worn = TwinParams(n)
    worn.friction_scale[1] = (3.0, 2.0)
    worn.friction_add[2] = (0.4, 0.02)
    bent = TwinParams(n)
    bent.length_scale[1] = 1.01
    for minutes, params in ((0.0, TwinParams(n)), (90.0, TwinParams(n)), (5.0, worn),
                            (400.0, worn), (30.0, bent), (31.0, bent)):
        fric = beagle.friction_factors(minutes)
        robot = beagle.variant.with_parameters(length_scale=params.length_scale)
        compiled = mujoco.MjModel.from_xml_string(
            twin_mjcf(robot, beagle.options(beagle.gains, fric, params)))
        assert model_arrays(beagle.model(beagle.gains, fric, params)) == model_arrays(compiled)
    # friction faults and drift reuse one compiled model, a longer link needs its own
    assert len(beagle._models) == 2


def test_controls_of_other_gains_are_their_own(beagle) -> None:
    """The servo column, kept for the twin's own gains, is what those gains give afresh; other
    gains get their own."""
    gains = type(beagle.gains)(beagle.gains.kp * 4.0, beagle.gains.kd * 2.0)
    n = beagle.robot.n_joints
    def servo(g):  # the servo column's set-point, computed afresh
        return beagle.fine.q + (g.kd * beagle.fine.qd + beagle.tau_ff) / g.kp

    assert beagle.controls([], beagle.gains)[:, :n].tobytes() == servo(beagle.gains).tobytes()
    assert beagle.controls([], gains)[:, :n].tobytes() == servo(gains).tobytes()
    assert servo(gains).tobytes() != servo(beagle.gains).tobytes()


def test_start_controls_are_the_first_row_of_the_controls(beagle) -> None:
    other = type(beagle.gains)(beagle.gains.kp * 0.25, beagle.gains.kd * 0.5)
    for gains in (beagle.gains, other):
        assert beagle.start_controls(gains).tobytes() == beagle.controls([], gains)[0].tobytes()


class Relabel(Fault):
    """A sensor fault that replaces its channel rather than writing into it."""

    where = "sensor"

    def component(self) -> str:
        return "S:q_fb_1"

    def corrupt(self, channels, t, rngs) -> None:
        channels["q_fb_1"] = channels["q_fb_1"] + 1.0


def test_recorded_channels_are_what_the_faults_leave(beagle) -> None:
    """The recording holds every channel as measured and then corrupted, whether a fault
    writes into the measured channel or replaces it."""
    sensors = load("sensors", "beagle2")
    healthy = simulate_recording(beagle, sensors, [], 1, 4, 1)
    bias = EncoderBias(joint=2, severity=0.01)
    faulty = simulate_recording(beagle, sensors, [Relabel(), bias], 1, 4, 1)
    names = list(healthy.channel_names)
    for k, name in enumerate(names):
        shift = {"q_fb_1": 1.0, "q_fb_2": np.radians(0.01)}.get(name, 0.0)
        np.testing.assert_allclose(faulty.data[..., k], healthy.data[..., k] + shift, atol=1e-12)


@pytest.mark.parametrize("kind", ["inverse_dynamics", "gravity"])
def test_feedforward_by_blocks_of_distinct_rows_is_the_whole_motions(beagle, kind) -> None:
    from robodiag_sim.twin import FEEDFORWARD_BLOCK, _feedforward

    from robodiag.robot.control import feedforward

    fine = beagle.fine
    rows = np.concatenate([fine.q, fine.qd, fine.qdd], axis=1)
    distinct = 1 + int((rows[1:] != rows[:-1]).any(axis=1).sum())
    assert distinct > 2 * FEEDFORWARD_BLOCK and distinct < len(fine.t)  # blocks; dwells
    whole = feedforward(beagle.robot, fine.q, fine.qd, fine.qdd, kind)
    assert _feedforward(beagle.robot, fine, kind).tobytes() == whole.tobytes()


def test_a_cycle_after_a_faulty_one_is_a_fresh_twins(beagle) -> None:
    """The control buffer and physics data a twin reuses from cycle to cycle keep nothing of
    the cycle before: a healthy cycle after a collision equals it on a new twin, bit for bit."""
    from robodiag_sim.faults import build_faults

    sensors = load("sensors", "beagle2")
    collision = build_faults(OmegaConf.create({"faults": [
        {"name": "collision", "joint": 2, "severity": 5.0, "onset": 1.0, "duration": 0.1},
        {"name": "servo_offset", "joint": 1, "severity": 4.0, "onset": 2.0, "duration": 0.3},
    ]}), beagle.robot)
    simulate_recording(beagle, sensors, collision, 1, 6, 1)
    after = simulate_recording(beagle, sensors, [], 1, 6, 1)
    fresh = build_twin(load("robot", "beagle2"), load("task", "beagle2_deploy"))
    assert after.data.tobytes() == simulate_recording(fresh, sensors, [], 1, 6, 1).data.tobytes()
