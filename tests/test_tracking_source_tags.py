"""The parent run's source tags name the commit and branch of the checkout robodiag runs from."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

import robodiag
from robodiag.tracking_verdicts import source_tags


def _git(*args: str) -> str:
    root = Path(robodiag.__file__).resolve().parent
    done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True)
    return done.stdout.strip() if done.returncode == 0 else ""


def test_source_tags_name_the_commit_and_the_branch() -> None:
    commit = _git("rev-parse", "HEAD")
    if not commit:
        pytest.skip("robodiag does not run from a git checkout here")
    tags = source_tags()
    assert tags["mlflow.source.git.commit"] == commit
    assert tags["mlflow.source.git.branch"] == _git("rev-parse", "--abbrev-ref", "HEAD")
    assert "\n" not in "".join(tags.values())
