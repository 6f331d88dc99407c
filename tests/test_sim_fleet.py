"""sim.acquire_fleet: many units, each its own robot draw, faults over severities; bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.registry import get_stage
from robodiag.testing import compose

TINY = ["fleet=small", "fleet.units=2", "fleet.joints=[5]", "fleet.severities=[0.5,2.0]",
        "fleet.reference=2", "fleet.healthy=1"]


def _cfg(overrides: list[str]):
    cfg = compose(["+robot=delta_drv90l", *overrides])
    return OmegaConf.create({k: cfg.get(k) for k in ("robot", "sensors", "acquire", "fleet")})


def test_each_unit_is_its_own_robot_and_faults_scale_with_the_severity_factor(
        tmp_path: Path) -> None:
    cfg = _cfg(TINY)
    ctx = StageContext("fleet", "sim.acquire_fleet", tmp_path, quiet=True)
    rec = get_stage("sim.acquire_fleet").fn({}, cfg, ctx)["fleet_operations"]
    lab = {k: np.asarray(v) for k, v in rec.labels.items()}
    # per unit: 2 commissioning + 1 healthy + friction and belt at 2 factors + held-out kinds
    # (encoder bias on joint 5, payload on joint 5) at factor 1
    assert sorted(set(lab["unit"].tolist())) == [1000, 1001] and rec.n_cycles == 2 * 9
    one = lab["unit"] == 1000
    assert sorted(zip(lab["role"][one], lab["kind"][one], lab["severity_factor"][one],
                      strict=True)) == [
        ("heldout", "encoder_bias", 1.0), ("heldout", "payload", 1.0),
        ("reference", "normal", 0.0), ("reference", "normal", 0.0),
        ("train", "belt_looseness", 0.5), ("train", "belt_looseness", 2.0),
        ("train", "friction", 0.5), ("train", "friction", 2.0), ("train", "normal", 0.0)]
    friction = one & (lab["kind"] == "friction")
    assert sorted(lab["severity"][friction].tolist()) == [1.0, 4.0]  # 0.5 and 2 x severity 2
    assert set(lab["condition"][friction].tolist()) == {"friction_j5"}
    # two units differ (own manufacturing draw), the same unit again is the same
    ref = (lab["role"] == "reference")
    tau = rec.channel("tau_fb_5")
    a, b = tau[ref & one].mean(axis=0), tau[ref & ~one].mean(axis=0)
    within = np.abs(tau[ref & one][0] - tau[ref & one][1]).mean()  # noise only
    assert np.abs(a - b).mean() > 1.5 * within
    # more friction: more torque against the motion on the swept joint
    qd = np.sign(rec.channel("qd_cmd_5"))
    odd = (tau * qd).mean(axis=1)
    assert odd[friction & (lab["severity_factor"] == 2.0)] > odd[friction & (
        lab["severity_factor"] == 0.5)]


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["fleet.severities=[-0.5,1.0]"], "must hold numbers > 0"),
        (["+fleet.kinds.friction.scale=[coulomb]"], "names 'coulomb', which its fault has no"),
        (["+fleet.kinds.link.fault={name:link_deflection,link:2,severity:0.6,shorten:true}",
          "fleet.severities=[1.0,2.0]"], "severity factor 2 of kind 'link' on joint 2 is beyond "
         "the fault model"),
        (["fleet.joints=[7]"], "fleet.joints: joint 7 has no diagnostic operation"),
        (["fleet.heldout_kinds.payload.joints=[9]"], "joint 9 has no diagnostic operation"),
        (["fleet.units=0"], "fleet.units must be an integer >= 1"),
        (["+fleet.kinds.normal={fault:{name:friction}}"], "reserved"),
    ],
)
def test_bad_fleet_settings_are_config_errors_before_any_simulation(overrides, message) -> None:
    cfg = _cfg(["fleet=small", *overrides])
    with pytest.raises(ConfigError, match=message) as err:
        get_stage("sim.acquire_fleet").check(cfg)
    assert "\n" not in str(err.value)


def test_a_joint_with_no_diagnostic_operation_is_refused_for_the_current_robot() -> None:
    cfg = compose(["+robot=delta_drv90l", "acquire.diagnostic.joints=[7]"])
    node = OmegaConf.create({k: cfg.get(k) for k in ("robot", "sensors", "fault", "acquire",
                                                    "fleet")})
    with pytest.raises(ConfigError, match="joint 7"):
        get_stage("sim.acquire_diagnostic_current").check(node)
