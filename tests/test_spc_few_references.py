"""Few, short references (judge loo_rms) and like with like (motion aligned, motion differs)."""

from __future__ import annotations

import continuous_support as cs
import numpy as np
import pytest

import robodiag
from robodiag.errors import DataError


def _detect(args, tracking_args, run_dir_args):
    return robodiag.run(["+stage=detect", *args, *tracking_args, *run_dir_args])


def test_voraus_friction_alarmed_on_joint_1_normal_runs_judged_leave_one_out(
        voraus_parquet, tracking_args, run_dir_args):
    summary = _detect(["+robot=voraus_yaskawa", f"data.path={voraus_parquet}",
                       "data.recordings=all"], tracking_args, run_dir_args)
    detect = summary["stages"]["detect"]["summary"]
    assert detect["judge"] == "loo_rms"
    assert "3 reference cycles < spc.few_references=10" in detect["judge_reason"]
    assert summary["alarmed_cycles"] == [0]  # run 12, AXIS_FRICTION; runs 755/1702/1703 not
    assert summary["most_responsible_joint"] == 1
    ratios = [r["ratio"] for r in detect["loo_rms"]]
    assert ratios[0] > 1.5 and max(ratios[1:]) < 1.0  # the stated margin (docs/own-data.md)


def test_alignment_recovers_known_shifts_and_holds_the_ends():
    from robodiag.alignment import best_shifts, shift_cycles

    rng = np.random.default_rng(4)
    q = cs.command(1, rng)[:200]
    shifts = np.array([0, 3, -4, 5, -1])
    n = q.shape[0]
    cycles = np.stack([q[np.clip(np.arange(n) - s, 0, n - 1)] for s in shifts])
    found = best_shifts(cycles, q, 5)
    np.testing.assert_array_equal(found, -shifts)  # the shift that undoes each delay
    back = shift_cycles(cycles, found)
    inner = slice(10, n - 10)
    np.testing.assert_allclose(back[:, inner], np.broadcast_to(q, back.shape)[:, inner])


def _continuous(tmp_path, speed: dict[str, float]) -> str:
    return str(cs.write_csv(cs.log(speed=speed), tmp_path / "continuous.csv"))


@pytest.mark.slow
def test_recordings_at_another_speed_are_not_judged_motion_differs(tmp_path, tracking_args,
                                                                    run_dir_args):
    csv = _continuous(tmp_path, {"normal_later": 1.25})
    summary = _detect(["+robot=continuous_arm", f"data.path={csv}"], tracking_args,
                      run_dir_args)
    detect = summary["stages"]["detect"]["summary"]
    differs = detect["motion_differs"]
    assert [d["cycle"] for d in differs] == list(range(10))  # the 10 faster normal cycles
    assert all("duration" in d["why"] and "tolerance 10 %" in d["why"] for d in differs)
    assert set(summary["alarmed_cycles"]) == set(range(10, 18))  # the worn ones, same speed


@pytest.mark.slow
def test_a_matching_reference_judges_the_cycles_at_that_speed(tmp_path, tracking_args,
                                                             run_dir_args):
    csv = _continuous(tmp_path, {"normal": 1.25, "normal_later": 1.25, "worn": 1.25})
    summary = _detect(["+robot=continuous_arm", f"data.path={csv}"], tracking_args,
                      run_dir_args)
    assert summary["stages"]["detect"]["summary"]["motion_differs"] == []
    assert set(summary["alarmed_cycles"]) == set(range(10, 18))


@pytest.mark.slow
def test_no_cycle_of_the_reference_motion_is_exit_2(tmp_path, tracking_args, run_dir_args):
    csv = _continuous(tmp_path, {"normal_later": 1.25, "worn": 1.25})
    with pytest.raises(DataError, match="no cycle follows the reference's motion .*record a "
                                        "reference of this motion"):
        _detect(["+robot=continuous_arm", f"data.path={csv}"], tracking_args, run_dir_args)
