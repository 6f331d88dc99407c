"""Continuous logs cut into cycles (data.cycles), from every source, and the inputs people have."""

from __future__ import annotations

import continuous_support as cs
import numpy as np
import pytest

import robodiag
from robodiag import registry
from robodiag.errors import ConfigError, DataError

CYCLES = {"by": "motion", "min_length": 1.0}
TABLE = {"time": "time", "label": "condition", "normal": ["normal"], "sample_time": 0.01}


def _read(name: str, **kwargs):
    return registry.create("source", name, **kwargs).read()


@pytest.fixture(scope="module")
def log():
    return cs.log()


def _check_cycles(rec, report) -> None:
    # 12 + 10 + 8 round trips; the rest at A before the first move is set aside, per stretch
    assert rec.labels["condition"].tolist() == ["normal"] * 12 + ["normal_later"] * 10 + \
        ["worn"] * 8
    runs = report.cycles.summary()["runs"]
    assert [r["cycles"] for r in runs.values()] == [12, 10, 8]
    assert all(r["reasons"] == {"shorter than min_length 1 s": 1} for r in runs.values())
    # each cycle starts at rest at pose A and passes pose B
    q = rec.stack("q_cmd")
    assert np.abs(q[:, 0] - cs.POSE_A).max() < 0.003 * 1.2  # 0.3 % of the travel
    assert np.abs(q.max(axis=1) - np.maximum(cs.POSE_A, cs.POSE_B)).max() < 1e-3
    length = cs.MOVE_S * 2 + cs.DWELL_S * 2
    assert np.abs(rec.labels["cycle_s"] - length).max() <= 0.2


def test_csv_parquet_and_mcap_bags_give_the_same_cycles(tmp_path, log, joint_state_bag):
    csv = cs.write_csv(log, tmp_path / "log.csv")
    parquet = cs.write_parquet(log, tmp_path / "log.parquet")
    bags, labels = cs.write_bags(log, tmp_path, joint_state_bag, storage="mcap")
    rec_csv, rep_csv = _read("csv", path=str(csv), channels=cs.TABLE_MAP, cycles=CYCLES, **TABLE)
    rec_pq, rep_pq = _read("parquet", path=str(parquet), channels=cs.TABLE_MAP, cycles=CYCLES,
                           **TABLE)
    rec_bag, rep_bag = _read("ros2bag", path=bags, labels=labels, channels=cs.BAG_MAP,
                             cycles=CYCLES, normal=["normal"], sample_time=0.01)
    for rec, report in ((rec_csv, rep_csv), (rec_pq, rep_pq), (rec_bag, rep_bag)):
        _check_cycles(rec, report)
        assert "cut by motion: normal: 12 cycle(s), 1 set aside" in report.text().replace(
            "normal_mcap ", "")
    np.testing.assert_array_equal(rec_pq.data, rec_csv.data)
    np.testing.assert_allclose(rec_bag.data, rec_csv.data, atol=1e-9)
    assert rec_csv.meta["time_report"]["segmentation"]["set_aside"] == 3


def test_several_csv_files_a_glob_headerless_files_and_a_ros1_bag(tmp_path, log):
    parts = cs.by_condition(log)
    for condition, part in parts.items():
        cs.write_csv(part, tmp_path / f"{condition}.csv")
        cs.write_csv(part, tmp_path / f"{condition}.txt", header=False)
    one = dict(TABLE, label=None, time="time", normal=["normal"])
    files = [str(tmp_path / f"{c}.csv") for c in parts]
    rec_list, _ = _read("csv", path=files, labels=list(parts), channels=cs.TABLE_MAP,
                        cycles=CYCLES, **one)
    _check_cycles(rec_list, _read("csv", path=files, labels=list(parts), channels=cs.TABLE_MAP,
                                  cycles=CYCLES, **one)[1])
    # a glob is sorted: normal, normal_later, worn
    rec_glob, _ = _read("csv", path=str(tmp_path / "*.csv"), labels=list(parts),
                        channels=cs.TABLE_MAP, cycles=CYCLES, **one)
    np.testing.assert_array_equal(rec_glob.data, rec_list.data)
    headerless, _ = _read("csv", path=str(tmp_path / "*.txt"), labels=list(parts),
                          columns=list(log), channels=cs.TABLE_MAP, cycles=CYCLES, **one)
    np.testing.assert_array_equal(headerless.data, rec_list.data)
    bags = [_ros1_bag(tmp_path / f"{c}.bag", part) for c, part in parts.items()]
    rec_ros1, _ = _read("ros2bag", path=bags, labels=list(parts), channels=cs.BAG_MAP,
                        cycles=CYCLES, normal=["normal"], sample_time=0.01)
    np.testing.assert_allclose(rec_ros1.data, rec_list.data, atol=1e-9)


def _ros1_bag(path, part) -> str:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    js = store.types["sensor_msgs/msg/JointState"]
    header, time = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    names = [f"joint_{j + 1}" for j in range(cs.JOINTS)]
    stamps = np.round((part["time"] + 1_700_000_000.0) * 1e9).astype(np.int64)
    with Writer(path) as writer:
        conn = writer.add_connection("/joint_states", js.__msgtype__, typestore=store)
        for i, ns in enumerate(stamps.tolist()):
            msg = js(header=header(seq=i, stamp=time(sec=ns // 10**9, nanosec=ns % 10**9),
                                   frame_id="base"), name=names,
                     position=np.array([part[f"q_fb_{j + 1}"][i] for j in range(cs.JOINTS)]),
                     velocity=np.array([part[f"q_cmd_{j + 1}"][i] for j in range(cs.JOINTS)]),
                     effort=np.array([part[f"tau_{j + 1}"][i] for j in range(cs.JOINTS)]))
            writer.write(conn, ns, store.serialize_ros1(msg, js.__msgtype__))
    return str(path)


def test_cut_by_column_and_by_time(tmp_path, log):
    cols = dict(log)
    period = round((cs.MOVE_S * 2 + cs.DWELL_S * 2) / cs.SAMPLE_TIME)
    cols["program"] = (np.arange(cols["time"].size) // period).astype(float)
    csv = cs.write_csv(cols, tmp_path / "marked.csv")
    rec, report = _read("csv", path=str(csv), channels=cs.TABLE_MAP, **TABLE,
                        cycles={"by": "column", "column": "program", "shape_tolerance": 0})
    assert report.cycles.method == "column"
    assert np.median(rec.labels["cycle_s"]) == pytest.approx(period * cs.SAMPLE_TIME)
    rec_t, report_t = _read("csv", path=str(csv), channels=cs.TABLE_MAP, **TABLE,
                            cycles={"by": "time", "window": 1.0, "shape_tolerance": 0})
    assert np.median(rec_t.labels["cycle_s"]) == pytest.approx(1.0)
    assert rec_t.n_cycles > rec.n_cycles


def test_a_cycle_of_another_shape_is_set_aside_with_its_reason(tmp_path, log):
    cols = dict(log)
    q = cols["q_cmd_4"].copy()
    stretch = (cols["time"] > 5.0) & (cols["time"] < 6.0)  # inside the 3rd round trip
    q[stretch] += 0.4
    cols["q_cmd_4"] = q
    csv = cs.write_csv(cols, tmp_path / "odd.csv")
    rec, report = _read("csv", path=str(csv), channels=cs.TABLE_MAP, cycles=CYCLES, **TABLE)
    normal = report.cycles.runs["normal"]
    assert normal["cycles"] == 11 and normal["set_aside"] == 2
    assert "motion differs from the typical cycle by more than shape_tolerance 0.1: 1" in \
        "; ".join(f"{k}: {v}" for k, v in normal["reasons"].items())


def test_one_column_mapped_to_two_channels(tmp_path, log):
    csv = cs.write_csv(log, tmp_path / "log.csv")
    parquet = cs.write_parquet(log, tmp_path / "log.parquet")
    channels = [*cs.TABLE_MAP, {"column": "cur_2", "kind": "current", "joint": 2},
                {"column": "cur_2", "name": "tau_motor_2", "kind": "tau_fb", "joint": 2,
                 "scale": float(cs.TORQUE_CONSTANT[1])}]
    for name, path in (("csv", csv), ("parquet", parquet)):
        rec, _ = _read(name, path=str(path), channels=channels, cycles=CYCLES, **TABLE)
        np.testing.assert_allclose(rec.channel("tau_motor_2"), rec.channel("tau_fb_2"))
        np.testing.assert_allclose(rec.channel("current_2") * cs.TORQUE_CONSTANT[1],
                                   rec.channel("tau_fb_2"))


def test_a_map_naming_two_columns_for_one_channel_is_one_line():
    channels = [{"column": "q_fb_1", "kind": "q_fb", "joint": 1},
                {"column": "position_1", "kind": "q_fb", "joint": 1}]
    with pytest.raises(ConfigError, match=r"channel q_fb_1 given twice \(columns 'q_fb_1' and "
                                          r"'position_1'\)"):
        registry.create("source", "csv", path="x.csv", channels=channels)


def test_acquire_reports_the_cycles_and_detect_alarms_the_worn_ones(tmp_path, log,
                                                                  tracking_args, run_dir_args):
    csv = cs.write_csv(log, tmp_path / "continuous.csv")
    summary = robodiag.run(["+robot=continuous_arm", "+stage=detect", f"data.path={csv}",
                            *tracking_args, *run_dir_args])
    assert summary["status"] == "finished"
    read = summary["stages"]["acquire"]["summary"]
    assert read["segmentation"]["runs"]["worn"]["cycles"] == 8
    assert read["reference_cycles"] == 12 and read["cycles"] == 18
    # the 8 worn cycles, none of the 10 held-out normal ones
    assert set(summary["alarmed_cycles"]) == set(range(10, 18))


def test_fewer_than_two_reference_cycles_names_the_count_per_run(tmp_path, log,
                                                                 tracking_args, run_dir_args):
    plan = (("normal", 1, 1), ("worn", 3, 3))
    csv = cs.write_csv(cs.log(plan), tmp_path / "continuous.csv")
    with pytest.raises(DataError, match=r"found 1 reference cycle\(s\).*per run: normal 1 kept "
                                        r"of 2, worn 3 kept of 4"):
        robodiag.run(["+robot=continuous_arm", "+stage=acquire", f"data.path={csv}",
                      *tracking_args, *run_dir_args])


@pytest.mark.slow
def test_positions_and_currents_only_run_acquire_baseline_detect(tmp_path, log, tracking_args,
                                                                 run_dir_args):
    csv = cs.write_csv(log, tmp_path / "continuous.csv")
    summary = robodiag.run(["+robot=continuous_arm", "data=continuous_currents", "+stage=detect",
                            f"data.path={csv}", *tracking_args, *run_dir_args])
    assert summary["status"] == "finished"
    text = summary["stages"]["baseline"]["summary"]["charts_built_from"]
    assert "charts built from q_err, qd_err, tau_err of joints 1, 2, 3, 4, 5, 6" in text
    assert "q_cmd = reference motion" in text and "tau_fb = motor current x torque" in text
    assert set(summary["alarmed_cycles"]) == set(range(10, 18))


def test_a_current_without_torque_constant_is_one_line():
    channels = [{"column": "q_fb_{j}", "joints": [1, 2], "kind": "q_fb"},
                {"column": "cur_1", "kind": "current", "joint": 1, "torque_constant": 0.9},
                {"column": "cur_2", "kind": "current", "joint": 2}]
    with pytest.raises(ConfigError, match=r"channels\[2\]: current channel current_2 \(column "
                                          r"'cur_2'\) has no torque_constant"):
        registry.create("source", "csv", path="x.csv", channels=channels,
                        stand_ins={"tau_fb": "current"})


def test_cycles_shorter_than_the_chart_group_are_one_line(tmp_path, log, tracking_args,
                                                          run_dir_args):
    csv = cs.write_csv(log, tmp_path / "continuous.csv")
    with pytest.raises(DataError, match=r"cycles of 3 samples \(0.03 s\) are shorter than the "
                                        r"chart's group size chart.n=5"):
        robodiag.run(["+robot=continuous_arm", "+stage=baseline", f"data.path={csv}",
                      "data.cycles.by=time", "+data.cycles.window=0.03",
                      "data.cycles.min_length=0", "data.cycles.shape_tolerance=0",
                      *tracking_args, *run_dir_args])
