"""sim.acquire_diagnostic / sim.acquire_diagnostic_current on composed delta_drv90l configs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.paths import conf_dir
from robodiag.registry import get_stage


def compose(overrides: list[str]):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from robodiag.schema import register_configs

    register_configs()
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        cfg = hydra_compose("config", overrides=["+robot=delta_drv90l", *overrides])
    return OmegaConf.create({k: cfg.get(k) for k in ("robot", "sensors", "fault", "acquire",
                                                     "fleet")})


def run(name: str, cfg, tmp_path: Path) -> dict:
    return get_stage(name).fn({}, cfg, StageContext("s", name, tmp_path, quiet=True))


def test_operations_hold_every_class_labelled_and_seeded_per_class(tmp_path: Path) -> None:
    cfg = compose(["acquire.diagnostic.operations={normal:2,friction_j5:3,belt_looseness_j5:2}"])
    ops = run("sim.acquire_diagnostic", cfg, tmp_path)["operations"]
    assert list(ops.labels["condition"]) == ["normal"] * 2 + ["friction_j5"] * 3 + [
        "belt_looseness_j5"] * 2
    assert list(ops.labels["fault"]) == ["none"] * 2 + ["friction"] * 3 + ["belt_looseness"] * 2
    assert list(ops.meta["segments"]) == ["5"] and ops.sample_time == pytest.approx(0.006)
    assert len(set(ops.labels["seed"].tolist())) == 7  # own stream per class
    qd = ops.channel("qd_cmd_5")
    assert np.abs(qd).max() > 0.5 and np.abs(ops.channel("qd_cmd_4")).max() == 0  # joint 5 only
    # friction raises the joint-5 torque variance of the sweep; the twin is seeded
    tau_var = ops.channel("tau_fb_5").var(axis=1)
    assert tau_var[2:5].min() > tau_var[:2].max()
    again = run("sim.acquire_diagnostic", cfg, tmp_path)["operations"]
    np.testing.assert_array_equal(again.data, ops.data)


def test_current_operations_follow_the_configured_fault(tmp_path: Path) -> None:
    cfg = compose(["fault=belt_looseness_j5", "acquire.diagnostic.current=2"])
    cur = run("sim.acquire_diagnostic_current", cfg, tmp_path)["diagnostic_current"]
    role = cur.labels["role"]
    assert list(role) == ["reference"] * 3 + ["current"] * 2  # commissioning, then current
    assert list(cur.labels["fault"][role == "current"]) == ["belt_looseness"] * 2
    assert list(cur.labels["fault"][role == "reference"]) == ["none"] * 3
    assert set(cur.labels["joint"].tolist()) == {5} and set(cur.labels["unit"].tolist()) == {0}


def test_current_operations_sweep_the_joint_a_follow_up_names(tmp_path: Path) -> None:
    cfg = compose(["acquire.diagnostic.joints=[2]", "acquire.diagnostic.current=1"])
    cur = run("sim.acquire_diagnostic_current", cfg, tmp_path)["diagnostic_current"]
    assert set(cur.labels["joint"].tolist()) == {2} and cur.meta["joints"] == [2]
    assert np.abs(cur.channel("qd_cmd_2")).max() > 0.5
    assert np.abs(cur.channel("qd_cmd_5")).max() == 0


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("acquire.diagnostic.operations=0", "class 'normal' has no operations"),
        ("acquire.diagnostic.operations={loose:3}", "names unknown class\\(es\\) \\['loose'\\]"),
        ("acquire.diagnostic.current=0", "acquire.diagnostic.current must be an integer >= 1"),
        ("+acquire.diagnostic.speed=3", "unknown key 'acquire.diagnostic.speed'"),
        ("acquire.diagnostic.joints=[]", "acquire.diagnostic.joints must be a list of joints"),
        ("~acquire.diagnostic.classes.friction_j5 ~acquire.diagnostic.classes.belt_looseness_j5",
         "needs at least two classes"),
    ],
)
def test_bad_diagnostic_settings_are_config_errors(override, message) -> None:
    cfg = compose(override.split())
    with pytest.raises(ConfigError, match=message):
        get_stage("sim.acquire_diagnostic").check(cfg)
