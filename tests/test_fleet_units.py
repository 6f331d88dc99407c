"""Units on a real store (toy stages): robot.unit tagged, per-unit results, work hours from
the store, +stage=history and +stage=fleet, and their bad inputs."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest
import toy_plugins  # noqa: F401  (registers the toy plugins)

import robodiag
from robodiag.errors import ConfigError
from robodiag.registry import stage

CONF = Path(__file__).resolve().parent / "conf"

PIPELINE = """name: toy_fleet
stages:
  acquire: toy.make
  baseline: toy.double
  detect: toy.judge
  report: toy.after
  train: fleettest.shared
  history: fleet.history
  fleet: fleet.view
follow_ups:
  detect:
    - {when: schedule.health_due, run: report}
"""

ROBOT = """# @package _global_
defaults:
  - override /pipeline: toy_fleet
  - override /rules: toy_rules
  - _self_
robot:
  name: toyfleet
  unit: null
ext:
  toy: {n: 4, limit: 1.0e9, sleep: 0.0}
schedule:
  session_hours: 100.0
  health_every_work_hours: 150.0
"""


@stage("fleettest.shared", makes={"shared": "numbers"}, config=("robot", "ext"),
       fleet_wide=True)
def shared(inputs, cfg, ctx):
    """A result of the robot type, shared by its units."""
    import numpy as np

    assert "unit" not in cfg.robot, "a fleet-wide stage does not see robot.unit"
    return {"shared": {"values": np.arange(3.0), "n": 3}}


@pytest.fixture(scope="module")
def conf(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("fleetconf")
    shutil.copytree(CONF, root, dirs_exist_ok=True)
    (root / "pipeline" / "toy_fleet.yaml").write_text(PIPELINE)
    (root / "robot" / "toyfleet.yaml").write_text(ROBOT)
    return root


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> list[str]:
    path = tmp_path_factory.mktemp("fleetstore")
    return [f"tracking.path={path / 'mlflow.db'}", f"tracking.artifacts={path / 'art'}"]


def run(conf: Path, store: list[str], run_dir: Path, *overrides: str) -> dict:
    return robodiag.run(["--config-dir", str(conf), "+robot=toyfleet", *store,
                         f"hydra.run.dir={run_dir}", "quiet=true", *overrides])


@pytest.fixture(scope="module")
def judged(conf, store, tmp_path_factory) -> dict[str, dict]:
    """Unit a judged three times (its health due at the second), unit b once with a fault."""
    tmp = tmp_path_factory.mktemp("runs")
    out = {}
    for name, unit, extra in (("a1", "a", ()), ("a2", "a", ()), ("a3", "a", ()),
                              ("b1", "b", ("ext.toy.limit=1",))):
        out[name] = run(conf, store, tmp / name, "+stage=detect", f"robot.unit={unit}", *extra)
    return out


def test_units_carry_their_tag_and_own_results(judged, conf, store, tmp_path):
    from mlflow.tracking import MlflowClient

    uri = judged["a1"]["tracking_uri"]
    parent = MlflowClient(uri).get_run(judged["a1"]["run_ids"]["parent"])
    stage_run = MlflowClient(uri).get_run(judged["a1"]["run_ids"]["baseline"])
    assert parent.data.tags["robot.unit"] == "a" and stage_run.data.tags["robot.unit"] == "a"
    assert judged["a2"]["stages"]["acquire"]["reused"] is True  # the unit's own result
    other = run(conf, store, tmp_path / "c", "+stage=acquire", "robot.unit=c")
    assert other["stages"]["acquire"]["reused"] is False  # another unit: its own result
    first = run(conf, store, tmp_path / "t1", "+stage=train", "robot.unit=a")
    second = run(conf, store, tmp_path / "t2", "+stage=train", "robot.unit=c")
    assert second["stages"]["train"]["reused"] is True  # a fleet-wide result serves every unit
    assert second["stages"]["train"]["reused_from"] == first["run_ids"]["train"]


def test_work_hours_add_up_per_unit_until_health_is_evaluated(judged):
    a1, a2, a3, b1 = (judged[k] for k in ("a1", "a2", "a3", "b1"))
    assert [a1["work_hours"], a2["work_hours"], a3["work_hours"]] == [100.0, 200.0, 100.0]
    assert "follow_up" not in a1 and a2["follow_up"]["run"] == "report"
    assert a2["health_evaluated"] is True and a3["health_evaluated"] is False
    assert b1["work_hours"] == 100.0  # unit b counts its own hours


def test_fleet_ranks_the_faulty_unit_first(judged, conf, store, tmp_path):
    summary = run(conf, store, tmp_path / "fleet", "+stage=fleet")
    ranking = summary["ranking"]
    assert [(r["unit"], r["state"]) for r in ranking[:2]] == [("b", "FAULT"), ("a", "OK")]
    assert summary["worst_unit"] == "b" and summary["fault"] == 1
    html = (tmp_path / "fleet" / "stages" / "fleet" / "files" / "fleet.html").read_text()
    assert 'data-unit="b" data-state="FAULT"' in html


def test_history_of_a_unit(judged, conf, store, tmp_path):
    summary = run(conf, store, tmp_path / "h", "+stage=history", "robot.unit=a")
    assert summary["sessions"] == 3 and summary["faults"] == 0
    assert summary["first_alarm_run"] is None
    files = tmp_path / "h" / "stages" / "history" / "files"
    rows = list(csv.DictReader((files / "history.csv").open()))
    assert [float(r["work_hours"]) for r in rows] == [100.0, 200.0, 100.0]
    assert [r["run_id"] for r in rows] == [judged[k]["run_ids"]["parent"]
                                           for k in ("a1", "a2", "a3")]
    assert (files / "history.png").read_bytes()[:4] == b"\x89PNG"


def test_unknown_unit_names_the_known_ones(judged, conf, store, tmp_path):
    with pytest.raises(ConfigError, match=r"unknown unit 'zz'.*known units: a, b"):
        run(conf, store, tmp_path / "u", "+stage=history", "robot.unit=zz")


@pytest.mark.parametrize("unit", ["../etc", "a/b", "x\\y", ".hidden"])
def test_unit_names_with_path_characters_are_refused(conf, store, tmp_path, unit):
    with pytest.raises(ConfigError, match=r"is not a plain unit name"):
        run(conf, store, tmp_path / "bad", "+stage=detect", f"robot.unit={unit}")
    assert not (tmp_path / "bad").exists()  # refused before any stage ran


def test_bad_unit_on_the_command_line_is_one_line_exit_2(conf, tmp_path, robodiag_cli):
    done = robodiag_cli("--config-dir", str(conf), "+robot=toyfleet", "+stage=detect",
                        "robot.unit=../../etc", "tracking=none",
                        f"hydra.run.dir={tmp_path / 'bad'}")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "robot.unit='../../etc' is not a plain unit name" in lines[0]
    assert "Traceback" not in done.stderr and not (tmp_path / "bad").exists()
