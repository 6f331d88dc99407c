"""spc.baseline and spc.detect on synthetic 6-axis Recordings: alarms, table, files, bad input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import robodiag_spc.plugin  # noqa: F401
from spc_support import config, run_baseline, run_detect

from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.testing import synthetic_recording as make_recording


@pytest.fixture(scope="module")
def reference():
    return make_recording(30, seed=1)


@pytest.fixture(scope="module")
def baseline(reference, tmp_path_factory):
    return run_baseline(reference, config(), tmp_path_factory.mktemp("baseline"))


@pytest.fixture(scope="module")
def mixed():
    return Recording.concat([make_recording(4, seed=2), make_recording(4, "friction", seed=3),
                             make_recording(4, "belt", seed=4)])


@pytest.fixture(scope="module")
def result(mixed, baseline, tmp_path_factory):
    return run_detect(mixed, baseline, config(), tmp_path_factory.mktemp("detect"))


def test_baseline_bundle_records_what_it_was_learned_on(baseline) -> None:
    assert baseline["robot"] == "delta_drv90l"
    assert baseline["n_samples"] == 2411 and baseline["n_reference_cycles"] == 30
    assert len(baseline["channels"]) == 19
    assert baseline["chart"]["center"].shape == (2407, 1)


def test_table_counts_per_cycle_like_tables_2_and_3(result, mixed) -> None:
    rows = result["files"]["spc_table.json"]["rows"]
    assert len(rows) == 12 and [r["condition"] for r in rows[::4]] == ["normal", "friction", "belt"]
    det = result["spc_detection"]
    assert det["rule_counts"].shape == (12, 1, 8)
    assert [r["rule1"] for r in rows] == det["rule_counts"][:, 0, 0].tolist()
    # rule 1 is "beyond the Xbar limits": the two columns agree
    assert all(r["rule1"] == r["xbar_beyond_3sigma"] for r in rows)
    normal = rows[:4]
    assert all(r[f"rule{k}"] < t for r in normal for k, t in ((1, 50), (5, 100), (6, 300),
                                                              (8, 200)))
    header = result["files"]["spc_table.csv"].splitlines()[0].split(",")
    assert header[:6] == ["cycle", "condition", "fault", "seed", "xbar_beyond_3sigma",
                          "r_beyond_3sigma"]


def test_belt_fault_alarms_and_normal_cycles_do_not(result) -> None:
    summary = result["summary"]
    assert summary["fault_detected"] is True
    assert set(range(8, 12)) <= set(summary["alarmed_cycles"])
    assert not set(range(4)) & set(summary["alarmed_cycles"])
    assert summary["first_alarm"]["cycle"] in summary["alarmed_cycles"]


def test_contributions_name_joint_5(result) -> None:
    assert result["summary"]["most_responsible_joint"] == 5
    assert all(t["channel"].endswith("_5") for t in result["summary"]["top_channels"][:2])
    rows = result["files"]["spc_table.json"]["rows"]
    alarmed = set(result["summary"]["alarmed_cycles"])
    # the joint is named on alarmed cycles only (the one-component chart misses the friction)
    assert all(r["top_joint"] == (5 if r["cycle"] in alarmed else "") for r in rows[4:])
    assert all(r["top_joint"] == "" for r in rows[:4])


def test_t2_spe_judge_catches_friction_that_the_one_component_chart_misses(
    mixed, baseline, result, tmp_path
) -> None:
    friction = [r for r in result["files"]["spc_table.json"]["rows"] if r["fault"] == "friction"]
    assert all(r["rule1"] <= 50 for r in friction)  # one PC: under rule 1's threshold
    res = run_detect(mixed, baseline, config(**{"spc.judge": "t2_spe"}), tmp_path)
    alarmed = set(res["summary"]["alarmed_cycles"])
    assert set(range(4, 12)) <= alarmed and not alarmed & set(range(4))


def test_no_alarm_on_held_out_normal_cycles(baseline, tmp_path) -> None:
    res = run_detect(make_recording(20, seed=7), baseline, config(**{"spc.judge": "any"}),
                     tmp_path)
    assert res["summary"]["fault_detected"] is False and res["summary"]["n_alarmed"] == 0
    assert res["summary"]["most_responsible_joint"] is None


def test_files_are_charts_and_tables(result, mixed) -> None:
    from robodiag_spc.plots import pick_cycles

    files = result["files"]
    for name in ("xbar_chart.png", "r_chart.png", "t2_chart.png", "spe_chart.png"):
        assert hasattr(files[name], "savefig")
    # the Xbar chart draws the picked cycles' series (plot_cycles 6), then UCL, LCL and CL
    det = result["spc_detection"]
    picked = pick_cycles([str(c) for c in mixed.labels["condition"]], 6)
    lines = files["xbar_chart.png"].axes[0].lines
    assert len(picked) == 6 and len(lines) == len(picked) + 3
    for line, c in zip(lines, picked, strict=False):
        np.testing.assert_array_equal(line.get_ydata(), det["xbar"][c, 0])
    t2_lines = files["t2_chart.png"].axes[0].lines
    np.testing.assert_allclose(t2_lines[len(picked)].get_ydata(), det["t2_limit"])
    assert set(result["metrics"]) >= {"alarm_cycles", "rule1_mean", "xbar_beyond_mean"}
    assert "cycles alarmed" in result["text"]


def test_segments_are_alarmed_on_their_own(mixed, baseline, tmp_path) -> None:
    res = run_detect(mixed, baseline, config(**{"spc.segments": [[0, 800], [800, 2411]]}),
                     tmp_path)
    alarms = res["spc_detection"]["alarms"]
    assert {a["segment"] for a in alarms} <= {0, 1} and alarms
    first = [a for a in alarms if a["segment"] == 0 and a["source"] == "rule1"]
    assert all(a["threshold"] == pytest.approx(50 * 800 / 2411, abs=1e-3) for a in first)
    assert all(a["sample"] < 800 for a in first)
    assert all(a["time_s"] == pytest.approx(a["sample"] * 0.006) for a in alarms)


def test_two_components_chart_each(mixed, reference, tmp_path) -> None:
    cfg = config(**{"projection.n_components": 2})
    res = run_detect(mixed, run_baseline(reference, cfg, tmp_path), cfg, tmp_path)
    row = res["files"]["spc_table.json"]["rows"][0]
    assert "pc1.rule1" in row and "pc2.rule8" in row
    assert "xbar_chart_pc2.png" in res["files"]


# ------------------------------------------------------------------- bad input
def test_recording_with_other_channels_is_rejected(mixed, baseline, tmp_path) -> None:
    fewer = mixed.select_channels([n for n in mixed.channel_names if n != "tau_fb_5"])
    with pytest.raises(DataError, match="lacks channel\\(s\\) tau_fb_5 that the spc baseline"):
        run_detect(fewer, baseline, config(), tmp_path)


def test_recording_of_another_length_is_rejected(baseline, tmp_path) -> None:
    with pytest.raises(DataError, match="2000 samples per cycle, the spc baseline 2411"):
        run_detect(make_recording(2, seed=5, n_samples=2000), baseline, config(), tmp_path)


def test_baseline_from_another_robot_is_rejected(mixed, baseline, tmp_path) -> None:
    with pytest.raises(DataError, match="learned on robot 'delta_drv90l', but the configured"):
        run_detect(mixed, baseline, config(**{"robot.name": "beagle2"}), tmp_path)
    other = replace(mixed, meta={**mixed.meta, "robot": "other_arm"})
    with pytest.raises(DataError, match="but .* is 'other_arm'"):
        run_detect(other, baseline, config(), tmp_path)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_or_inf_in_a_channel_is_rejected(mixed, baseline, tmp_path, bad) -> None:
    data = mixed.data.copy()
    data[3, 100, mixed.index("q_fb_2")] = bad
    with pytest.raises(DataError, match="'q_fb_2' has 1 NaN/inf values \\(first at cycle 3"):
        run_detect(replace(mixed, data=data), baseline, config(), tmp_path)


def test_stale_or_foreign_baseline_and_bad_settings(mixed, baseline, reference, tmp_path) -> None:
    with pytest.raises(DataError, match="built with chart"):
        run_detect(mixed, baseline, config(**{"chart.n": 4}), tmp_path)
    with pytest.raises(DataError, match="schema"):
        run_detect(mixed, {"schema": "fpde_bounds/1"}, config(), tmp_path)
    with pytest.raises(ConfigError, match="unknown key 'spc.segmnts'"):
        run_detect(mixed, baseline, config(**{"spc.segmnts": 3}), tmp_path)
    with pytest.raises(ConfigError, match="spc.segments: range \\[0, 3000\\]"):
        run_detect(mixed, baseline, config(**{"spc.segments": [[0, 3000]]}), tmp_path)
    with pytest.raises(ConfigError, match="spc.judge"):
        run_detect(mixed, baseline, config(**{"spc.judge": "r"}), tmp_path)
    with pytest.raises(DataError, match="fault\\(s\\) friction"):
        run_baseline(make_recording(3, "friction", seed=9), config(), tmp_path)
    with pytest.raises(DataError, match="at least 2 normal cycles"):
        run_baseline(reference.select_cycles([0]), config(), tmp_path)
