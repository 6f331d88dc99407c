"""What a run says in MLflow's runs table: string verdicts as tags, the settings the user
chose as params, where the code came from, and a one-line description."""

from __future__ import annotations

import getpass
import subprocess
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

#: MLflow's tag of a run's description (shown on the run page).
DESCRIPTION_TAG = "mlflow.note.content"
#: The verdict tags, in the order they are filled.
VERDICT_TAGS = ("verdict", "diagnosis", "rhi_level", "joint", "model")


def _text(value: Any) -> str | None:
    if value is None or isinstance(value, (dict, list)):
        return None
    if isinstance(value, bool):
        return "yes" if value else "no"
    return str(value)


def verdict_tags(summary: Mapping[str, Any]) -> dict[str, str]:
    """The string verdicts of a stage summary: ``verdict`` (FAULT / OK from
    ``fault_detected``), ``diagnosis``, ``rhi_level``, ``joint`` (``joint`` or
    ``weakest_joint``), ``model`` (``model_name``, with ``v<model_version>``)."""
    tags: dict[str, str] = {}
    if isinstance(summary.get("fault_detected"), bool):
        tags["verdict"] = "FAULT" if summary["fault_detected"] else "OK"
    for key in ("diagnosis", "rhi_level"):
        if (text := _text(summary.get(key))) is not None:
            tags[key] = text
    joint = summary.get("joint", summary.get("weakest_joint"))
    if (text := _text(joint)) is not None:
        tags["joint"] = text
    if (name := _text(summary.get("model_name"))) is not None:
        version = summary.get("model_version")
        tags["model"] = f"{name} v{version}" if isinstance(version, int) else name
    return tags


@cache
def _git(root: str, *args: str) -> str:
    try:
        done = subprocess.run(["git", "-C", root, *args], capture_output=True, text=True,
                              timeout=5)
    except (OSError, subprocess.SubprocessError):
        return ""
    return done.stdout.strip() if done.returncode == 0 else ""


def source_tags() -> dict[str, str]:
    """MLflow's source tags: the command, the user, and the git commit (branch, remote) of
    the checkout robodiag runs from, where it is one."""
    root = str(Path(__file__).resolve().parent)
    tags = {"mlflow.source.type": "LOCAL", "mlflow.source.name": "robodiag",
            "mlflow.user": _user()}
    # the commit, then the branch ("HEAD" when detached), from one git process
    commit, _, branch = _git(root, "rev-parse", "HEAD", "--abbrev-ref", "HEAD").partition("\n")
    if commit:
        tags["mlflow.source.git.commit"] = commit
        if branch:
            tags["mlflow.source.git.branch"] = branch
        if remote := _git(root, "config", "--get", "remote.origin.url"):
            tags["mlflow.source.git.repoURL"] = remote
        if _git(root, "status", "--porcelain", "--untracked-files=no"):
            tags["mlflow.source.git.dirty"] = "true"
    return tags


def _user() -> str:
    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return "unknown"


def description(what: str, tags: Mapping[str, str], reused_from: str | None = None) -> str:
    """A one-line run description: what ran, its verdicts, and where a reused result is from."""
    parts = [what]
    if "verdict" in tags:
        parts.append("FAULT DETECTED" if tags["verdict"] == "FAULT" else "no fault detected")
    parts += [f"{key} {tags[key]}" for key in VERDICT_TAGS[1:] if key in tags]
    line = "; ".join(parts)
    if reused_from:
        line += f" (reused from run {reused_from})"
    return line.replace("\n", " ")[:500]
