"""The separately packaged example plugin (examples/plugin_template), seen by path as an
installed distribution (conftest.py): its new kind, its component of an existing kind, its
stage and config groups are used by name from the command line, with no --config-dir and no
'+', listed with the package that registered them, and tracked in MLflow like first-party
runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import robodiag
from robodiag.fingerprint import code_version, fingerprint

TEMPLATE_STAGES = Path(__file__).resolve().parents[1] / "examples" / "plugin_template" / (
    "robodiag_template") / "stages.py"
# small twin runs: the drift stage and spc.detect share one acquire result
FAST = ["+robot=delta_drv90l", "acquire.reference_cycles=8", "acquire.cycles=2"]


def test_listing_names_the_plugin_and_its_package(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "robodiag", "+stage=plugins",
                           f"hydra.run.dir={tmp_path}"], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    origin = "[template, robodiag-plugin-template]"
    assert "smoother (smooths a series along its last axis; kind of template): 1" in out
    lines = out.splitlines()
    assert any(line.split()[0] == "moving_average" and origin in line for line in lines
               if line.startswith("  ") and line.split())
    assert any(line.split()[0] == "streak" and origin in line for line in lines
               if line.startswith("  ") and line.split())
    assert any(line.split()[0] == "template.drift" and origin in line for line in lines
               if line.startswith("  ") and line.split())
    flowing = " ".join(out.split())  # the group list wraps at 100 columns
    assert "drift [template]" in flowing and "smoother [template]" in flowing


def test_stage_group_and_components_by_name_tracked_in_mlflow(tracking_args, run_dir_args):
    from mlflow.tracking import MlflowClient

    summary = robodiag.run([*FAST, "pipeline=spc_drift", "+stage=drift", "smoother=wide",
                            "drift=strict", "drift.joints=[4,5]", *tracking_args,
                            *run_dir_args])
    assert summary["status"] == "finished" and summary["pipeline"] == "spc_drift"
    assert summary["fault_detected"] is True and summary["worst_joint"] == 5
    assert summary["stages"]["drift"]["summary"]["drifted_joints"] == [5]
    run = MlflowClient(summary["tracking_uri"]).get_run(summary["run_ids"]["drift"])
    tags = run.data.tags
    assert tags["plugin"] == "template.drift" and tags["component.smoother"] == "moving_average"
    assert "+robodiag_template." in tags["code_version"]
    assert run.data.metrics["max_drift_sigma"] > 3.0
    assert run.info.status == "FINISHED"
    parent = MlflowClient(summary["tracking_uri"]).get_run(summary["run_ids"]["parent"])
    assert parent.data.params["smoother.window"] == "15"  # the preset wide, by name
    assert parent.data.params["drift.threshold"] == "3.0"  # the preset strict, by name

    detect = robodiag.run([*FAST, "+stage=detect", "rules=streak", "rules.k=7",
                           "spc.judge=xbar_r", *tracking_args, *run_dir_args])
    assert detect["stages"]["acquire"]["reused"] is True  # the same twin recordings
    child = MlflowClient(detect["tracking_uri"]).get_run(detect["run_ids"]["detect"])
    assert child.data.tags["component.rules"] == "streak"
    assert isinstance(detect["fault_detected"], bool)


def test_editing_the_plugin_changes_no_first_party_fingerprint():
    before = {name: fingerprint(name, {"x": 1}, {}) for name in ("spc.baseline", "template.drift")}
    text = TEMPLATE_STAGES.read_text()
    try:
        TEMPLATE_STAGES.write_text(text + "\n# an edit of the plugin's source\n")
        code_version.cache_clear()
        after = {name: fingerprint(name, {"x": 1}, {}) for name in before}
    finally:
        TEMPLATE_STAGES.write_text(text)
        code_version.cache_clear()
    assert after["spc.baseline"] == before["spc.baseline"]
    assert after["template.drift"] != before["template.drift"]
    assert fingerprint("template.drift", {"x": 1}, {}) == before["template.drift"]
