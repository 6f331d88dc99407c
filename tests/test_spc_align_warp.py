"""Bounded time warp (spc.motion_warp): cycles at a slightly different speed are judged at the
reference's pace; beyond the bound their motion differs from the reference."""

from __future__ import annotations

import continuous_support as cs
import numpy as np
import pytest

import robodiag
from robodiag.errors import ConfigError
from robodiag.recording import ChannelSpec, Recording

N = 400


def _motion(t: np.ndarray) -> np.ndarray:
    """A smooth 2-joint motion at instants t (samples)."""
    s = t / (N - 1)
    return np.stack([np.sin(2 * np.pi * s), 0.5 * np.cos(3 * np.pi * s)], axis=-1)


def _cycles(speeds: list[float]) -> Recording:
    """One cycle per speed: the motion run `speed` times faster, then a torque-like channel."""
    t = np.arange(N)
    q = np.stack([_motion(np.minimum(t * v, N - 1)) for v in speeds])
    tau = q[:, :, :1] * 3.0
    specs = (ChannelSpec("q_cmd_1", "q_cmd", 1), ChannelSpec("q_cmd_2", "q_cmd", 2),
             ChannelSpec("tau_fb_1", "tau_fb", 1))
    return Recording(np.concatenate([q, tau], axis=2), specs, 0.01,
                     labels={"cycle_s": np.array([N * 0.01 / v for v in speeds])})


def test_warp_recovers_the_speed_within_the_bound_and_not_beyond():
    from robodiag_spc import align

    target = _motion(np.arange(N).astype(float))
    rec = _cycles([1.0, 1.05, 0.96, 1.3])
    aligned, shifts, scales = align.warp_align(rec, target, "q_cmd", 5, 0.1)
    drift = 1.0 / (N - 1)  # the fine grid: one sample of drift over the cycle
    np.testing.assert_allclose(scales[:3], [1.0, 1 / 1.05, 1 / 0.96], atol=drift)
    assert scales[3] == pytest.approx(0.9)  # 1/1.3 = 0.77 is beyond the bound: clipped
    check = align.check_motion(aligned, target, "q_cmd", N * 0.01, 0.1, 0.05, scales)
    assert check.differs.tolist() == [False, False, False, True]
    assert check.path[:2].max() < 0.01  # the slower one lacks its end (cut at N samples)
    assert check.path[:3].max() < 0.05 < check.path[3]
    # the other channels follow the same warp: the torque is the warped angle's, sample by sample
    np.testing.assert_allclose(aligned.data[:, :, 2], 3.0 * aligned.data[:, :, 0])
    # without the warp (shifts only) the faster cycles do not fit the reference
    shifted, _ = align.align(rec, target, "q_cmd", 5)
    plain = align.check_motion(shifted, target, "q_cmd", N * 0.01, 0.1, 0.05)
    assert plain.differs[1:].all()


def test_motion_warp_out_of_range_is_a_config_error():
    from robodiag_spc.settings import parse_settings

    assert parse_settings({}).motion_warp == 0.0  # off by default
    with pytest.raises(ConfigError, match=r"spc.motion_warp: must be a share in \[0, 0.5\)"):
        parse_settings({"motion_warp": 0.7})


def _detect(tmp_path, speed: float, args: list[str], tracking_args, run_dir_args) -> dict:
    csv = cs.write_csv(cs.log(speed={"normal_later": speed}), tmp_path / "continuous.csv")
    return robodiag.run(["+stage=detect", "+robot=continuous_arm", f"data.path={csv}",
                         "spc.judge=loo_rms", *args, *tracking_args, *run_dir_args])


@pytest.mark.slow
def test_cycles_at_105_percent_speed_are_judged_with_a_10_percent_warp(tmp_path, tracking_args,
                                                                        run_dir_args):
    summary = _detect(tmp_path, 1.05, ["spc.motion_warp=0.1"], tracking_args, run_dir_args)
    detect = summary["stages"]["detect"]["summary"]
    assert detect["motion_differs"] == []  # all 10 faster normal cycles judged
    assert set(summary["alarmed_cycles"]) == set(range(10, 18))  # the worn ones only
    scales = detect["aligned_time_scale"]
    assert all(0.9 <= a < 1.0 for a in scales[:10])  # judged at the reference's pace
    assert max(r["ratio"] for r in detect["loo_rms"][:10]) < 1.0


@pytest.mark.slow
def test_without_the_warp_or_beyond_it_the_motion_differs(tmp_path, tracking_args,
                                                          run_dir_args):
    plain = _detect(tmp_path, 1.05, [], tracking_args, run_dir_args)
    assert plain["stages"]["detect"]["summary"]["motion_differs"]  # shifts alone do not fit
    summary = _detect(tmp_path, 1.3, ["spc.motion_warp=0.1"], tracking_args, run_dir_args)
    differs = summary["stages"]["detect"]["summary"]["motion_differs"]
    assert [d["cycle"] for d in differs] == list(range(10))  # the 1.3x cycles: not judged
    assert all("path distance" in d["why"] for d in differs)
    assert set(summary["alarmed_cycles"]) == set(range(10, 18))
