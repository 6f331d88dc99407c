"""Every stage's terminal output fits 100 columns and reads without Python reprs.

The fpde pipeline (beagle2: acquire, baseline, detect, report, scenarios, evaluate) and the spc
pipeline (delta_drv90l: acquire, baseline, detect, acquire_evaluation, health_baseline, health)
are run in-process with small counts and `quiet=false`; stdout and stderr are checked line by
line. Excluded from the width check: the runner's lines that hold a file path or URL (the
summary path, the MLflow links and the `mlflow ui` command), whose length depends on where the
test's store lies.
"""

from __future__ import annotations

import contextlib
import re
import sys
from pathlib import Path

import pytest

import robodiag

WIDTH = 100
REPR = re.compile(r"\b(None|True|False)\b|[{}]")
# the spc pipeline's detect alarm leads to diagnosis (another plugin's stages): not run here
NO_FOLLOW_UPS = "pipeline.follow_ups.detect=[]"
SMALL = ("acquire.cycles=2", "acquire.reference_cycles=12", NO_FOLLOW_UPS)


def _path_or_url(line: str) -> bool:
    return bool(re.search(r"https?://|sqlite:|\s/\S+/", line))


def render(capsys: pytest.CaptureFixture[str], tracking_args: list[str], run_dir: Path,
           *args: str) -> tuple[dict, list[str]]:
    """Run robodiag with `args`, return its summary and every terminal line it printed (stderr
    into stdout, so that the lines keep their order)."""
    capsys.readouterr()
    with contextlib.redirect_stderr(sys.stdout):
        summary = robodiag.run([*args, *tracking_args, f"hydra.run.dir={run_dir}",
                                "quiet=false"])
    out = capsys.readouterr()
    return summary, (out.out + out.err).splitlines()


def assert_readable(lines: list[str]) -> None:
    too_wide = [f"{len(x)}: {x}" for x in lines if len(x) > WIDTH and not _path_or_url(x)]
    assert not too_wide, "lines wider than 100 columns:\n" + "\n".join(too_wide)
    reprs = [x for x in lines if REPR.search(x) and not _path_or_url(x)]
    assert not reprs, "Python reprs in the terminal output:\n" + "\n".join(reprs)


def stage_block(lines: list[str], stage: str) -> list[str]:
    """The lines printed from `running <stage>` up to the next runner line."""
    start = next(i for i, x in enumerate(lines) if x.startswith(f"robodiag: {stage}: running"))
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("robodiag: ")),
               len(lines))
    return lines[start + 1:end]


def test_fpde_stages_fit_and_explain_their_abbreviations(capsys, tracking_args, tmp_path):
    summary, lines = render(capsys, tracking_args, tmp_path / "report", "+robot=beagle2",
                            "+stage=report")
    assert summary["fault_detected"] is True
    assert_readable(lines)
    for stage in ("acquire", "baseline", "detect", "report"):
        assert stage_block(lines, stage), f"stage {stage} printed nothing"
    detect = stage_block(lines, "detect")
    assert detect[0].startswith("FAULT DETECTED in 1 of 1 cycle(s): J1 (joint 1)")
    assert "2 (0.25-0.50 s): J2" in " ".join(detect)
    report = stage_block(lines, "report")
    assert report[0] == "reaction: emergency_stop (interval 2, 0.25-0.50 s, J2)"
    table = "\n".join(report)
    assert "interval  time (s) CIx CVx" in table
    # interval 2's CIxv: the paper's table has sample 336 (0.335 s at 1 kHz); the twin's robot
    # unit of seed 0 gives a few ms earlier
    row2 = next(x for x in report if x.split()[:2] == ["2", "0.25-0.50"])
    assert abs(float(row2.split()[6]) - 0.335) <= 0.005
    legend = table[table.index("Legend"):]
    for abbreviation in ("CI<v>", "CV<v>", "J<v>", "L<i>", "M<v>", "#: not faulty"):
        assert legend.count(abbreviation) == 1, abbreviation

    _, lines = render(capsys, tracking_args, tmp_path / "evaluate", "+robot=beagle2",
                      "+stage=evaluate", "scenarios.count=4")
    assert_readable(lines)
    assert stage_block(lines, "scenarios")
    evaluate = stage_block(lines, "evaluate")
    assert "fault cycles recall isolation false-alarm intervals" in [
        " ".join(x.split()) for x in evaluate if x.startswith("fault ")][0]


def test_spc_default_judge_alarms_by_rule_with_a_time_in_seconds(capsys, tracking_args,
                                                                  tmp_path):
    summary, lines = render(capsys, tracking_args, tmp_path / "paper", "+robot=delta_drv90l",
                            "+stage=detect", *SMALL)
    assert summary["judge"] == "xbar_r" and summary["center_ewma"] == 0.1
    assert_readable(lines)
    detect = stage_block(lines, "detect")
    verdict = " ".join(" ".join(detect[:3]).split())
    assert verdict.startswith("FAULT DETECTED: 2 of 2 cycles alarmed (judge xbar_r; by rule1")
    assert re.search(r"most responsible joint: 5 \(its top channel \w+_5,", verdict)
    table = [x.split() for x in detect if x.split()[1:3] == ["fault", "friction"]]
    # a per-sample rule fires at a time within the cycle, in seconds
    assert len(table) == 2 and all(row[3].startswith("rule") and 0 < float(row[4]) < 14.5
                                   and row[5] == "5" for row in table)


def test_spc_detect_fits_names_joint_5_and_times_in_seconds(capsys, tracking_args, tmp_path):
    summary, lines = render(capsys, tracking_args, tmp_path / "detect", "+robot=delta_drv90l",
                            "+stage=detect", "spc=default", *SMALL)
    assert summary["fault_detected"] is True and summary["most_responsible_joint"] == 5
    assert_readable(lines)
    detect = stage_block(lines, "detect")
    verdict = " ".join(" ".join(detect[:3]).split())
    assert verdict.startswith("FAULT DETECTED: 2 of 2 cycles alarmed (judge mpca")
    # the joint is named by one of its own channels, never by the accelerometer
    assert re.search(r"most responsible joint: 5 \(its top channel \w+_5,", verdict)
    assert "5 (acc_z" not in verdict
    table = [x.split() for x in detect if x.split()[1:3] == ["fault", "friction"]]
    assert len(table) == 2
    # a batch statistic fires when the cycle is complete: 'cycle', not the cycle's end time
    assert all(row[3].startswith("mpca_") and row[4] == "cycle" and row[5] == "5"
               for row in table)
    assert "@" not in "\n".join(detect)
    legend = "\n".join(detect[detect.index("Legend:"):])
    for abbreviation in ("Xbar>3s", "R1..R8", "T2>lim", "MPCA-SPE", "CUSUM", "at (s)"):
        assert abbreviation in legend, abbreviation


def test_spc_healthy_cycles_name_no_joint(capsys, tracking_args, tmp_path):
    summary, lines = render(capsys, tracking_args, tmp_path / "none", "+robot=delta_drv90l",
                            "+stage=detect", "fault=none", "spc=default", *SMALL)
    assert summary["fault_detected"] is False
    assert_readable(lines)
    detect = stage_block(lines, "detect")
    assert detect[0].startswith("No fault detected: 0 of 2 cycles alarmed (judge mpca)")
    rows = [x.split() for x in detect if x.split()[1:3] == ["normal", "none"]]
    assert len(rows) == 2
    # cycle, condition, fault, alarm '-', then the T2/SPE counts: no 'at' and no joint
    assert all(row[3] == "-" and len(row) == 4 + 5 for row in rows), rows


def test_health_stages_fit(capsys, tracking_args, tmp_path):
    _, lines = render(capsys, tracking_args, tmp_path / "health", "+robot=delta_drv90l",
                      "+stage=health", "acquire.evaluation.original=30",
                      "acquire.evaluation.current=10", "acquire.evaluation.joints=[5]")
    assert_readable(lines)
    for stage in ("acquire_evaluation", "health_baseline", "health"):
        assert stage_block(lines, stage), f"stage {stage} printed nothing"
    health = stage_block(lines, "health")
    assert re.match(r"FAULT DETECTED: RHI 0\.\d{3} \(\w[\w ]*\), below the alarm level 0\.5;",
                    health[0])
    assert "\t" not in "".join(health)
    row = next(x.split() for x in health if x.split()[:1] == ["5"])
    assert len(row) == 4 and all(0 <= float(v) <= 1 for v in row[1:])
    legend = " ".join(health[health.index(next(x for x in health if x.startswith("Legend"))):])
    assert "JAEI / JTI: joint angle error / torque index" in legend and "RHI: robot" in legend


def test_spc_verdict_names_the_accelerometer_apart_from_the_joint():
    from robodiag_spc.report import verdict_line

    top = [{"channel": "acc_z", "share": 0.41}, {"channel": "qd_err_5", "share": 0.3}]
    text = verdict_line(19, 100, "mpca", ["mpca_spe"], 5, ("qd_err_5", 0.3), top,
                        {"acc_z": 0, "qd_err_5": 5})
    assert text == ("FAULT DETECTED: 19 of 100 cycles alarmed (judge mpca; by mpca_spe); most "
                    "responsible joint: 5 (its top channel qd_err_5, 30 %); largest single "
                    "contribution: acc_z (41 %, not a joint channel)")


def _spc_row(cycle: int, fault: str, prefixes: list[str]) -> dict:
    row = {"cycle": cycle, "condition": "fault", "fault": fault, "seed": 0}
    for pre in prefixes:
        row.update({f"{pre}xbar_beyond_3sigma": 1215, f"{pre}r_beyond_3sigma": 34,
                    **{f"{pre}rule{r}": 1000 + r for r in range(1, 9)}})
    row.update(t2_beyond=1061, spe_beyond=1132, mpca_t2=1123.43, mpca_spe=118187.2,
               mpca_cusum=3.0, alarm="rule5", alarm_time_s=3.216, top_channel="acc_z",
               top_joint=5)
    return row


def test_spc_tables_fit_with_two_components_and_long_fault_names():
    from robodiag_spc.report import to_text

    fault = "belt_looseness+friction+encoder_bias+servo_offset"
    rows = [_spc_row(c, fault, ["pc1.", "pc2."]) for c in range(45)]
    lines = to_text(rows, limits={"mpca_t2": 855.36, "mpca_spe": 1809.4, "cusum_h": 8}).split("\n")
    assert max(map(len, lines)) <= WIDTH
    first = next(x.split() for x in lines if x.split()[:2] == ["0", "fault"])
    assert first[3:6] == ["rule5", "3.22", "5"] and first[2].endswith("~")
    # table 2: one row per cycle and component, with a PC column
    assert [x.split()[:2] for x in lines if x.split()[:4] == ["0", "2", "1215", "34"]]
    assert lines.count("... 5 more cycles in spc_table.csv") == 1


def test_fpde_table_continues_a_long_fault_list_under_its_column():
    from robodiag_fpde.table import columns, format_table

    cols = columns(["x", "y"])
    row = {c: "#" for c in cols} | {"interval": "3", "start_s": "0.500", "end_s": "0.750"}
    row["fault"] = ", ".join(["J1", "J2", "J3", "L1", "L2", "L3", "S:q_fb_1", "S:q_fb_2",
                              "S:qd_fb_3", "Mx", "My", "Mxv", "Myv", "S:ee_x", "S:ee_y"])
    lines = format_table([row], cols).split("\n")
    assert max(map(len, lines)) <= WIDTH and len(lines) > 3
    column = lines[0].index("fault")
    assert all(x[:column].strip() == "" and x[column] != " " for x in lines[3:])
    assert " ".join(x.strip() for x in lines[2:]).endswith(row["fault"].split(", ")[-1])
