"""The example plugin of docs/plugins.md ("Example: a new classifier"), written from the page
as it stands: a third-party classifier passes its contract check, is listed, trains, registers
and diagnoses through the CLI; nothing is installed (robodiag.testing.plugin_on_path)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "plugins.md"
SECTION = "## Example: a new classifier"
#: Fewer twin operations than the page's commands, the same stages.
SMALL = ["acquire.diagnostic.operations=10", "acquire.diagnostic.current=2"]


def example_files(root: Path) -> tuple[Path, list[str]]:
    """The section's files written under `root`; its project dir and its robodiag commands."""
    text = PAGE.read_text()
    start = text.index(SECTION)
    body = text[start:text.index("\n## ", start + len(SECTION))]
    commands = []
    for info, code in re.findall(r"```([^\n]*)\n(.*?)```", body, re.S):
        parts = info.split()
        if len(parts) == 2:
            path = root / parts[1]
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(code)
        elif parts == ["bash"]:
            commands += [line.split("#")[0].split() for line in code.splitlines()
                         if line.startswith("python -m robodiag")]
    return root / "gradient_boosting", commands


def run(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


def setup(tmp_path: Path) -> tuple[list[list[str]], dict[str, str], Path]:
    """The example written and put on the path: its commands, the environment, a work dir."""
    from robodiag.testing import plugin_on_path

    project, commands = example_files(tmp_path / "src")
    assert [c[3:] for c in commands] == [
        ["+stage=plugins"], ["+robot=delta_drv90l", "+stage=train", "classifier=boosted_trees"],
        ["+robot=delta_drv90l", "+stage=diagnose", "classifier=boosted_trees",
         "fault=friction_j5"]]
    paths = plugin_on_path(project, tmp_path / "site")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [*paths, str(ROOT), str(ROOT / "plugins"), os.environ.get("PYTHONPATH", "")])}
    work = tmp_path / "work"
    work.mkdir()
    return commands, env, work


def test_the_example_classifier_keeps_its_contract_and_is_listed(tmp_path):
    commands, env, work = setup(tmp_path)
    check = run(["-c", "from robodiag.testing import check_contract; "
                 "r = check_contract('classifier', 'boosted_trees'); "
                 "print(r.exercised, r.built_from)"], work, env)
    assert check.returncode == 0, check.stderr[-2000:]
    assert check.stdout.split() == ["True", "classifier=boosted_trees"]

    listing = run(commands[0][1:], work, env)
    assert listing.returncode == 0, listing.stderr[-2000:]
    assert any(line.split()[:1] == ["boosted_trees"] and line.endswith(
        "[gradient_boosting, robodiag-gradient-boosting]") for line in listing.stdout.splitlines())


@pytest.mark.slow  # the twin's diagnostic operations, a model trained and registered
def test_the_example_classifier_trains_registers_and_diagnoses(tmp_path):
    commands, env, work = setup(tmp_path)
    store = [f"tracking.path={tmp_path / 'mlflow.db'}", "train.model_name=example-boosting"]
    summaries = []
    for n, command in enumerate(commands[1:]):
        done = run([*command[1:], *SMALL, *store, f"hydra.run.dir={work / str(n)}"], work, env)
        assert done.returncode == 0, done.stderr[-2000:]
        summaries.append(json.loads((work / str(n) / "summary.json").read_text()))
    train, diagnose = summaries
    assert train["status"] == "finished" and train["model_version"] == 1
    assert train["stages"]["train"]["summary"]["model_name"] == "example-boosting"
    assert diagnose["model_classifier"] == "boosted_trees" and diagnose["model_version"] == 1
    assert diagnose["diagnosis"] == "friction_j5"
