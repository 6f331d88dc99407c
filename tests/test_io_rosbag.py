"""ROS 2 bags (sqlite3 and MCAP) of JointState at an irregular rate round-trip into a Recording."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robodiag import registry

GAP_AFTER = 120  # message index after which 4 messages (40 ms) are missing


def irregular_stamps(n: int, seed: int = 0) -> np.ndarray:
    """Header stamps (ns) about 10 ms apart (+-1 ms jitter), with one 50 ms gap."""
    rng = np.random.default_rng(seed)
    steps = 0.010 + rng.uniform(-0.001, 0.001, n - 1)
    steps[GAP_AFTER] = 0.050
    t = np.concatenate([[0.0], np.cumsum(steps)]) + 1_700_000_000.25
    return np.round(t * 1e9).astype(np.int64)


def signals(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth joint angles (rad), velocities (deg/s, as a non-SI driver writes) and efforts."""
    w = 2 * math.pi * 0.5
    pos = np.stack([0.3 * np.sin(w * t + j) for j in range(3)], axis=1)
    vel_deg = np.degrees(np.stack([0.3 * w * np.cos(w * t + j) for j in range(3)], axis=1))
    effort_mnm = 1000.0 * np.stack([2.0 + np.cos(w * t + j) for j in range(3)], axis=1)
    return pos, vel_deg, effort_mnm


MAP = [
    {"field": "position", "element": "joint_{j}", "joints": [1, 2, 3], "kind": "q_fb",
     "unit": "rad"},
    {"field": "velocity", "element": "joint_{j}", "joints": [1, 2, 3], "kind": "qd_fb",
     "unit": "deg/s"},
    {"field": "effort", "element": "joint_{j}", "joints": [1, 2, 3], "kind": "tau_fb",
     "unit": "mN*m"},
]


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_irregular_joint_states_round_trip_with_the_gap_reported(storage, tmp_path,
                                                                  joint_state_bag):
    stamps = irregular_stamps(300)
    t = (stamps - stamps[0]) * 1e-9
    pos, vel, eff = signals(t)
    bag = joint_state_bag(tmp_path / f"bag_{storage}", stamps, pos, vel, eff, storage=storage)
    source = registry.create("source", "ros2bag", path=str(bag), channels=MAP,
                             sample_time=0.01, labels=["normal"])
    rec, report = source.read()

    assert rec.channel_names == tuple(f"{k}_{j}" for k in ("q_fb", "qd_fb", "tau_fb")
                                      for j in (1, 2, 3))
    assert [c.unit for c in rec.channels] == ["rad"] * 3 + ["rad/s"] * 3 + ["N*m"] * 3
    assert [c.joint for c in rec.channels] == [1, 2, 3] * 3
    assert rec.sample_time == 0.01
    assert rec.n_cycles == 1 and rec.n_samples == int(t[-1] / 0.01 + 1e-6) + 1
    # resampled values equal the signals at the grid instants (linear interpolation error of
    # these smooth signals: < 2e-4 rad between 11 ms samples, < 4e-3 rad across the gap)
    grid = np.arange(rec.n_samples) * 0.01
    want_pos, want_vel, want_eff = signals(grid)
    err = np.abs(rec.stack("q_fb")[0] - want_pos)
    assert err.max() < 4e-3
    assert np.median(err) < 2e-4
    np.testing.assert_allclose(rec.stack("qd_fb")[0], np.radians(want_vel), atol=0.02)
    np.testing.assert_allclose(rec.stack("tau_fb")[0], want_eff / 1000.0, atol=0.02)
    assert report.resampled and report.gaps == 1
    assert report.largest_gap == pytest.approx(0.050, abs=1e-6)
    assert f"messages {GAP_AFTER}-{GAP_AFTER + 1}" in report.gap_at
    assert "1 gap(s)" in report.text() and "largest 50 ms" in report.text()
    assert rec.labels["condition"].tolist() == ["normal"]
    assert rec.meta["time_report"]["gaps"] == 1


def test_vectorised_joint_state_decoding_equals_rosbags(tmp_path, joint_state_bag):
    from robodiag_io.rosbag import decode_joint_states
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    stamps = irregular_stamps(200, seed=3)
    pos, vel, eff = signals((stamps - stamps[0]) * 1e-9)
    bag = joint_state_bag(tmp_path / "b", stamps, pos, vel, eff, names=["a", "bb", "c"])
    with Reader(bag) as reader:
        raws = [raw for _, _, raw in reader.messages()]
    fast = decode_joint_states(raws)
    store = get_typestore(Stores.LATEST)
    msgs = [store.deserialize_cdr(r, "sensor_msgs/msg/JointState") for r in raws]
    assert fast["names"] == ["a", "bb", "c"]
    np.testing.assert_array_equal(fast["stamp"], [m.header.stamp.sec * 10**9
                                                  + m.header.stamp.nanosec for m in msgs])
    for field in ("position", "velocity", "effort"):
        np.testing.assert_array_equal(fast["arrays"][field],
                                      np.stack([getattr(m, field) for m in msgs]))
    # a message whose layout differs (another joint name length) falls back to rosbags
    assert decode_joint_states(raws[:-1] + [raws[-1] + b"\x00" * 8]) is None


def test_receive_time_and_several_bags_make_several_runs(tmp_path, joint_state_bag):
    bags = []
    for k in range(2):
        stamps = np.arange(40 + 5 * k, dtype=np.int64) * 10_000_000 + 5 * 10**9
        pos = np.full((stamps.size, 3), float(k))
        bags.append(str(joint_state_bag(tmp_path / f"run{k}", stamps, pos)))
    source = registry.create("source", "ros2bag", path=bags, channels=MAP[:1],
                             time="receive", labels=["normal", "worn"])
    rec, report = source.read()
    assert rec.n_cycles == 2 and rec.n_samples == 40 and report.trimmed == 5
    assert not report.resampled and rec.sample_time == pytest.approx(0.01)
    assert rec.labels["condition"].tolist() == ["normal", "worn"]
    assert rec.labels["fault"].tolist() == ["none", "worn"]
    np.testing.assert_array_equal(rec.data[:, 0, 0], [0.0, 1.0])
