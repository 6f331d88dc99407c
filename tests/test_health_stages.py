"""health.baseline and health.evaluate on synthetic evaluation operations (no twin needed)."""

from __future__ import annotations

import json
from dataclasses import asdict, replace

import numpy as np
import pytest
import robodiag_health.plugin  # noqa: F401
from omegaconf import OmegaConf
from robodiag_health.settings import HealthSettings

from robodiag import artifacts
from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.recording import ChannelSpec, Recording, make_labels
from robodiag.registry import get_stage
from robodiag.testing import config_file

JOINTS, SEG, SIGMA_A, SIGMA_T = 6, 40, 1e-4, 0.05
N_SAMPLES = JOINTS * SEG
SEGMENTS = {str(j): [(j - 1) * SEG, j * SEG] for j in range(1, JOINTS + 1)}


def operations(n: int, seed: int, angle_shift: float = 0.0, torque_shift: float = 0.0,
               joint: int = 5, segments: bool = True) -> Recording:
    """`n` evaluation operations; a fault shifts `joint`'s error/torque (sigmas) in its segment."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, N_SAMPLES)
    specs, cols = [], []
    for j in range(1, JOINTS + 1):
        q_cmd = np.broadcast_to(0.3 * np.sin(2 * np.pi * j * t), (n, N_SAMPLES))
        err = 2e-4 * np.cos(2 * np.pi * t) + rng.normal(0, SIGMA_A, (n, N_SAMPLES))
        tau = 2.0 + np.sin(4 * np.pi * t) + rng.normal(0, SIGMA_T, (n, N_SAMPLES))
        if j == joint:
            own = slice(*SEGMENTS[str(j)])
            err[:, own] += angle_shift * SIGMA_A
            tau[:, own] += torque_shift * SIGMA_T
        specs += [ChannelSpec(f"q_cmd_{j}", "q_cmd", j, "rad"), ChannelSpec(f"q_fb_{j}", "q_fb", j,
                                                                            "rad"),
                  ChannelSpec(f"tau_fb_{j}", "tau_fb", j, "N*m")]
        cols += [q_cmd, q_cmd - err, tau]
    meta = {"robot": "synthetic", "source": "synthetic"}
    if segments:
        meta["segments"] = SEGMENTS
    return Recording(data=np.stack(cols, axis=-1), channels=tuple(specs), sample_time=0.006,
                     labels=make_labels(n), meta=meta).validate()


def config(**health):
    cfg = OmegaConf.create({
        "robot": {"name": "synthetic"},
        "fuzzy": OmegaConf.load(config_file("fuzzy", "rhi_mamdani")),
        "health": asdict(HealthSettings()),  # plain: health_settings checks it alone
    })
    for key, value in health.items():
        OmegaConf.update(cfg, f"health.{key}", value, merge=False)
    return cfg


def ctx(tmp_path, name):
    return StageContext(stage=name, plugin=f"health.{name}", run_dir=tmp_path, quiet=True)


def run_baseline(original, cfg, tmp_path):
    out = get_stage("health.baseline").fn({"eval_original": original}, cfg,
                                          ctx(tmp_path, "baseline"))
    path = artifacts.save(out["health_baseline"], "health_baseline", tmp_path, "health_baseline")
    return artifacts.load(path, "health_baseline")  # as the runner passes it on


def run_evaluate(current, baseline, cfg, tmp_path):
    out = get_stage("health.evaluate").fn({"eval_current": current, "health_baseline": baseline},
                                          cfg, ctx(tmp_path, "evaluate"))
    artifacts.save(out["health_result"], "health_result", tmp_path, "health_result")
    return out


@pytest.fixture(scope="module")
def original():
    return operations(30, seed=1)


@pytest.fixture(scope="module")
def baseline(original, tmp_path_factory):
    return run_baseline(original, config(), tmp_path_factory.mktemp("baseline"))


def test_baseline_is_per_sample_mean_and_sigma(original, baseline):
    assert baseline["joints"].tolist() == [1, 2, 3, 4, 5, 6]
    err = original.channel("q_cmd_3") - original.channel("q_fb_3")
    np.testing.assert_allclose(baseline["angle_error_mean"][:, 2], err.mean(axis=0))
    np.testing.assert_allclose(baseline["angle_error_sigma"][:, 2], err.std(axis=0, ddof=1))
    np.testing.assert_allclose(baseline["torque_sigma"][:, 5],
                               original.channel("tau_fb_6").std(axis=0, ddof=1))
    assert baseline["mask"].shape == (N_SAMPLES, JOINTS)
    assert baseline["mask"][:, 4].sum() == SEG and baseline["mask"][SEG * 4, 4]
    assert baseline["n_original"] == 30


def test_indices_follow_eq_14_on_each_joints_segment(original, baseline, tmp_path):
    from scipy.stats import norm

    current = operations(10, seed=2, angle_shift=1.0, torque_shift=3.0)
    paper = config(index={"name": "overlap", "relative_floor": 0.0})  # the paper's formula
    out = run_evaluate(current, baseline, paper, tmp_path)
    result = out["health_result"]
    own = slice(*SEGMENTS["5"])
    mo = (original.channel("tau_fb_5")[:, own]).mean(axis=0)
    sd = (original.channel("tau_fb_5")[:, own]).std(axis=0, ddof=1)
    mc = current.channel("tau_fb_5")[:, own].mean(axis=0)
    # Eq. 15 literally: twice the integral up to the midpoint of the larger-mean normal
    mu = np.maximum(mo, mc)
    expected = np.mean(2 * norm.cdf((mo + mc) / 2, loc=mu, scale=sd))
    assert result["jti"][4] == pytest.approx(expected, rel=1e-9)
    assert result["rti"] == pytest.approx(result["jti"].min())
    assert result["raei"] == pytest.approx(result["jaei"].min())
    # the default floors sigma at 5 % of the joint's RMS original torque over its own samples
    floored = np.maximum(sd, 0.05 * np.sqrt(np.mean(mo**2)))
    assert (floored > sd).all()  # the synthetic torque's spread lies below the floor
    default = run_evaluate(current, baseline, config(), tmp_path)["health_result"]
    expected = np.mean(2 * norm.cdf((mo + mc) / 2, loc=mu, scale=floored))
    assert default["jti"][4] == pytest.approx(expected, rel=1e-9)


def test_fault_on_joint_5_lowers_rhi_and_names_joint_5(baseline, tmp_path):
    normal = run_evaluate(operations(10, seed=2), baseline, config(), tmp_path)
    faulty = run_evaluate(operations(10, seed=2, angle_shift=1.5, torque_shift=4.0), baseline,
                          config(), tmp_path)
    worse = run_evaluate(operations(10, seed=2, angle_shift=3.5, torque_shift=12.0), baseline,
                         config(), tmp_path)
    s_normal, s_faulty, s_worse = normal["summary"], faulty["summary"], worse["summary"]
    assert s_normal["rhi"] >= 0.85 and not s_normal["fault_detected"]
    assert s_normal["rhi_level"] == "good"
    assert s_normal["rhi"] > s_faulty["rhi"] > s_worse["rhi"]
    assert s_faulty["weakest_joint"] == s_worse["weakest_joint"] == 5
    assert faulty["health_result"]["raei_joint"] == faulty["health_result"]["rti_joint"] == 5
    assert s_worse["fault_detected"] and s_worse["rhi_level"] == "severe_aging"
    assert set(s_worse) == {"fault_detected", "rhi", "rhi_level", "raei", "rti", "weakest_joint"}
    assert worse["metrics"]["jti_j5"] == pytest.approx(s_worse["rti"])


def test_alarm_level_is_configured(baseline, tmp_path):
    current = operations(10, seed=2)
    assert not run_evaluate(current, baseline, config(), tmp_path)["summary"]["fault_detected"]
    assert run_evaluate(current, baseline, config(alarm_level=0.95), tmp_path)["summary"][
        "fault_detected"]


def test_files_are_table_7_and_the_figures(baseline, tmp_path):
    from matplotlib.figure import Figure

    out = run_evaluate(operations(10, seed=2, torque_shift=4.0), baseline, config(), tmp_path)
    files = out["files"]
    assert set(files) == {"health_indices.csv", "health_indices.json", "rhi_surface.png",
                          "membership_functions.png"}
    lines = files["health_indices.csv"].splitlines()
    assert lines[0] == "index,joint_1,joint_2,joint_3,joint_4,joint_5,joint_6"
    assert lines[1].startswith("JAEI,") and lines[2].startswith("JTI,")
    assert float(lines[2].split(",")[5]) == pytest.approx(out["summary"]["rti"], rel=1e-5)
    assert files["health_indices.json"]["RHI"] == out["summary"]["rhi"]
    table = files["health_indices.json"]
    assert json.loads(json.dumps(table)) == table  # plain JSON types only
    assert isinstance(files["rhi_surface.png"], Figure)
    legend = files["rhi_surface.png"].axes[0].get_legend().get_texts()
    assert [t.get_text() for t in legend] == [f"this robot: RHI {out['summary']['rhi']:.3f}"]
    assert len(files["membership_functions.png"].axes) == 3
    for name in ("rhi_surface.png", "membership_functions.png"):
        artifacts.write_file(tmp_path, name, files[name])
        assert (tmp_path / name).stat().st_size > 10_000
    assert "JTI" in out["text"] and "weakest joint 5" in out["text"]
    plain = run_evaluate(operations(10, seed=2), baseline, config(plots=False), tmp_path)
    assert set(plain["files"]) == {"health_indices.csv", "health_indices.json"}


def test_whole_cycle_without_segments(tmp_path):
    original = operations(30, seed=1, segments=False)
    base = run_baseline(original, config(), tmp_path)
    assert base["mask"].all()
    out = run_evaluate(operations(10, seed=2, torque_shift=6.0, segments=False), base, config(),
                       tmp_path)
    assert out["summary"]["weakest_joint"] == 5


# ------------------------------------------------------------------------------- bad input
def test_too_few_operations_are_data_errors(original, baseline, tmp_path):
    with pytest.raises(DataError, match=r"eval_original has 12 .* at least 30 \(health.min_orig"):
        run_baseline(original.select_cycles(slice(0, 12)), config(), tmp_path)
    with pytest.raises(DataError, match=r"eval_current has 4 .* at least 10 \(health.min_current"):
        run_evaluate(operations(4, seed=2), baseline, config(), tmp_path)


def test_mismatched_operation_is_a_data_error(baseline, tmp_path):
    other = operations(10, seed=2)
    shorter = replace(other, data=other.data[:, :-1], meta={**other.meta, "segments": {
        **SEGMENTS, "6": [200, 239]}})
    with pytest.raises(DataError, match="not the operation of the health baseline"):
        run_evaluate(shorter, baseline, config(), tmp_path)
    moved = replace(other, meta={**other.meta, "segments": {**SEGMENTS, "5": [150, 200]}})
    with pytest.raises(DataError, match="segments differ from the health baseline"):
        run_evaluate(moved, baseline, config(), tmp_path)


def test_missing_or_nan_channel_is_a_data_error(original, tmp_path):
    no_tau = original.select_channels([c for c in original.channel_names if c != "tau_fb_2"])
    with pytest.raises(DataError, match="channel 'tau_fb_2' is missing"):
        run_baseline(no_tau, config(), tmp_path)
    data = original.data.copy()
    data[3, 17, original.index("q_fb_4")] = np.nan
    with pytest.raises(DataError, match=r"joint 4 angle error has 1 NaN.*cycle 3, sample 17"):
        run_baseline(replace(original, data=data), config(), tmp_path)
    bad = replace(original, meta={**original.meta, "segments": {**SEGMENTS, "2": [50, 10]}})
    with pytest.raises(DataError, match=r"segment of joint 2 is \[50, 10\]"):
        run_baseline(bad, config(), tmp_path)


def test_bad_health_config_is_a_config_error(original, baseline, tmp_path):
    with pytest.raises(ConfigError, match=r"health.alarm_level = 1.5 is outside \[0.0, 1.0\]"):
        run_evaluate(operations(10, seed=2), baseline, config(alarm_level=1.5), tmp_path)
    with pytest.raises(ConfigError, match=r"health.alarm_level = nan is outside"):
        run_evaluate(operations(10, seed=2), baseline, config(alarm_level=float("nan")), tmp_path)
    cfg = config()
    cfg.health.alarm = 0.3
    with pytest.raises(ConfigError, match=r"unknown key 'health.alarm'"):
        run_baseline(original, cfg, tmp_path)
    with pytest.raises(ConfigError, match=r"unknown index 'gauss'"):
        run_evaluate(operations(10, seed=2), baseline, config(index={"name": "gauss"}), tmp_path)
    cfg = config()
    cfg.fuzzy.rules[0].rti = "tiny"
    with pytest.raises(ConfigError, match=r"fuzzy.rules\[0\]: unknown rti set 'tiny'"):
        run_evaluate(operations(10, seed=2), baseline, cfg, tmp_path)
