"""Real data through data= sources: UCI LP1-LP5 (shipped) and the voraus-AD excerpt (not shipped).

The voraus test reads ../shared/data/ (fixture voraus_parquet) and skips where it is
absent: its licence (CC BY-NC-SA 4.0) does not allow shipping it with robodiag.
"""

from __future__ import annotations

import numpy as np
import pytest
from robodiag_io.uci import shipped_file

import robodiag
from robodiag import registry
from robodiag.errors import ConfigError

UCI_COUNTS = {  # instances and classes per learning problem (robotFailureInformation.txt)
    "lp1": (88, {"normal": 21, "collision": 17, "fr_collision": 16, "obstruction": 34}),
    "lp2": (47, {"normal": 20, "front_col": 6, "back_col": 7, "right_col": 5, "left_col": 9}),
    "lp3": (47, {"ok": 20, "slightly_moved": 9, "moved": 15, "lost": 3}),
    "lp4": (117, {"normal": 24, "collision": 72, "obstruction": 21}),
    "lp5": (164, {"normal": 44, "bottom_collision": 26, "bottom_obstruction": 21,
                  "collision_in_part": 47, "collision_in_tool": 26}),
}
UCI_CHANNELS = [{"column": c, "name": c, "kind": "force", "axis": c, "unit": "raw"}
                for c in ("Fx", "Fy", "Fz", "Tx", "Ty", "Tz")]


@pytest.mark.parametrize("problem", sorted(UCI_COUNTS))
def test_shipped_uci_files_read_into_cycles_of_15_by_6(problem):
    rec, report = registry.create("source", "uci", problem=problem, channels=UCI_CHANNELS,
                                  normal=["ok" if problem == "lp3" else "normal"]).read()
    count, classes = UCI_COUNTS[problem]
    assert rec.data.shape == (count, 15, 6) and rec.sample_time == 0.021
    values, counts = np.unique(rec.labels["condition"], return_counts=True)
    assert dict(zip(values.tolist(), counts.tolist(), strict=True)) == classes
    normal = rec.labels["fault"] == "none"
    assert normal.sum() == classes["ok" if problem == "lp3" else "normal"]
    assert not report.resampled and report.gaps == 0


def test_uci_values_are_the_file_rows_in_order():
    rec, _ = registry.create("source", "uci", problem="lp1", channels=UCI_CHANNELS).read()
    lines = shipped_file("lp1").read_text().splitlines()
    assert lines[0].strip() == "normal" == rec.labels["condition"][0]
    np.testing.assert_array_equal(rec.data[0, 0], [float(v) for v in lines[1].split()])
    np.testing.assert_array_equal(rec.data[0, 14], [float(v) for v in lines[15].split()])
    np.testing.assert_array_equal(rec.data[1, 0], [float(v) for v in lines[19].split()])


def test_uci_robot_makes_operations_and_names_its_missing_model(tracking_args, run_dir_args):
    summary = robodiag.run(["+robot=uci_lp3", "+stage=acquire", *tracking_args,
                            *run_dir_args])
    assert summary["status"] == "finished" and summary["operations"] == 47
    assert summary["classes"] == UCI_COUNTS["lp3"][1]
    with pytest.raises(ConfigError, match="robot 'uci_lp3' has no kinematic description.*"
                                          "needs a robot model"):
        robodiag.run(["+robot=uci_lp3", "+stage=acquire", "pipeline=spc", "tracking=none",
                      *run_dir_args])


def test_voraus_baseline_on_normal_runs_and_detect_on_the_friction_run(
        voraus_parquet, tracking_args, run_dir_args):
    summary = robodiag.run(["+robot=voraus_yaskawa", "+stage=detect", f"data.path={voraus_parquet}",
                            *tracking_args, *run_dir_args])
    assert summary["status"] == "finished" and summary["pipeline"] == "spc_data"
    read = summary["stages"]["acquire"]["summary"]  # the acquire stage's own summary
    assert read["reference_cycles"] == 3 and summary["n_cycles"] == 1
    assert read["samples"] == 99 and read["sample_time"] == 0.01
    assert read["resampled"] is True and read["gaps"] == 0
    assert read["trimmed_samples"] == 2 and read["channels"] == 42  # the mapped raw channels
    assert summary["stages"]["baseline"]["summary"]["channels"] == 18  # the SPC channels
    # 3 reference runs: below spc.few_references the leave-one-out judge loo_rms decides and
    # alarms the friction run on joint 1 (docs/own-data.md)
    assert summary["fault_detected"] is True and summary["judge"] == "loo_rms"
    assert summary["most_responsible_joint"] == 1
