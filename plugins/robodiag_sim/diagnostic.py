"""Stages ``sim.acquire_diagnostic`` and ``sim.acquire_diagnostic_current`` (paper 001 §3.2.1).

The diagnostic operation is the health evaluation operation (``acquire.evaluation.task``, one
joint at a time at constant speed out and back, the others locked), swept over
``acquire.diagnostic.joints``. Settings (``acquire.diagnostic``):

- ``classes``: class name -> fault config node (``{faults: [...]}``, as in ``conf/fault/``);
  robot configs fill it, e.g. ``- /fault@acquire.diagnostic.classes.friction_j5: friction_j5``;
- ``operations``: operations per class, an integer or ``{class: count}`` (paper: 120);
- ``current``: operations of the current robot (under ``fault``) for ``diagnose``;
- ``joints``: joints swept (null: the task's own; one joint or a list: a detection follow-up
  sets the joint detection named).

``operations`` is one Recording holding every class, the class name in
``labels["condition"]``; class k is simulated from stream ``OPERATIONS_STREAM + k`` of
``acquire.seed``. ``diagnostic_current`` is a separate stage, so a new ``fault`` re-simulates
only the few current operations, not the training set.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag.registry import stage
from robodiag_sim.acquire import (
    OPERATIONS_STREAM,
    STREAMS,
    acquire_settings,
    check_twin_settings,
    simulate_recording,
    sweep_task,
    sweep_twin,
)
from robodiag_sim.faults import build_faults, describe
from robodiag_sim.settings import DiagnosticSettings


def _positive_int(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(f"{where} must be an integer >= 1, got {value!r}")
    return value


def diagnostic_settings(cfg: Any) -> dict[str, Any]:
    """``acquire.diagnostic`` checked: classes, per-class counts, current count, joints."""
    acq = acquire_settings(cfg)  # keys and types checked
    settings = asdict(acq.diagnostic)
    classes = settings["classes"]
    if not isinstance(classes, Mapping) or len(classes) < 2:
        raise ConfigError(
            "acquire.diagnostic.classes needs at least two classes {name: {faults: [...]}}, got "
            f"{list(classes) if isinstance(classes, Mapping) else classes!r}; add one with "
            "'+fault@acquire.diagnostic.classes.<name>=<fault config>'"
        )
    for name, fault in classes.items():
        if not isinstance(fault, Mapping) or not isinstance(fault.get("faults", []), list):
            raise ConfigError(
                f"acquire.diagnostic.classes.{name} must be a fault config {{faults: [...]}}"
            )
    counts = settings["operations"]
    if isinstance(counts, Mapping):
        extra = set(counts) - set(classes)
        if extra:
            raise ConfigError(
                f"acquire.diagnostic.operations names unknown class(es) {sorted(extra)}; "
                f"classes: {', '.join(classes)}"
            )
        per_class = {c: counts.get(c, DiagnosticSettings().operations) for c in classes}
    else:
        per_class = {c: counts for c in classes}
    for name, count in per_class.items():
        if isinstance(count, int) and not isinstance(count, bool) and count < 1:
            raise ConfigError(
                f"class '{name}' has no operations (acquire.diagnostic.operations = {count}); "
                "every class needs >= 1 (paper: 120); remove the class or raise the count"
            )
        _positive_int(count, f"acquire.diagnostic.operations of class '{name}'")
    settings["operations"] = per_class
    _positive_int(settings["current"], "acquire.diagnostic.current")
    joints = settings["joints"]
    if isinstance(joints, int) and not isinstance(joints, bool):
        joints = settings["joints"] = [joints]  # one joint, e.g. the one detection named
    if joints is not None and (
        not isinstance(joints, list) or not joints or not all(isinstance(j, int) for j in joints)
    ):
        raise ConfigError(f"acquire.diagnostic.joints must be a list of joints, got {joints!r}")
    sweep_task(acq, joints)
    return settings


def _check(cfg: Any) -> None:
    diagnostic_settings(cfg)
    check_twin_settings(cfg.robot)


#: What the diagnostic operations depend on (not the cycle counts of ``acquire``).
SWEEP_KEYS = ("robot", "sensors", "acquire.seed", "acquire.start_min", "acquire.evaluation.task")


@stage(
    "sim.acquire_diagnostic",
    makes={"operations": "recording"},
    config=(*SWEEP_KEYS, "acquire.diagnostic.classes", "acquire.diagnostic.operations",
            "acquire.diagnostic.joints"),
    check=_check,
)
def acquire_diagnostic(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Simulate labelled diagnostic operations of every configured class (training data)."""
    settings = diagnostic_settings(cfg)
    twin, meta = sweep_twin(cfg, settings["joints"])
    acq = acquire_settings(cfg)
    seed, start_min = acq.seed, acq.start_min
    parts = []
    for k, (name, fault_cfg) in enumerate(settings["classes"].items()):
        faults = build_faults(fault_cfg, twin.robot)
        count = settings["operations"][name]
        rec = simulate_recording(
            twin, cfg.sensors, faults, count, seed, OPERATIONS_STREAM + k, ctx,
            f"diagnostic operations, class {name} ({describe(faults)})", meta,
            start_min,
        )
        rec.labels["condition"] = np.full(count, str(name))
        parts.append(rec)
    operations = Recording.concat(parts)
    operations.meta = {**operations.meta, "faults": [], "classes": list(settings["classes"])}
    counts = settings["operations"]
    return {
        "operations": operations.validate(),
        "metrics": {"operations": float(operations.n_cycles)},
        "summary": {"operations": operations.n_cycles, "classes": list(counts)},
        "text": (
            f"simulated {operations.n_cycles} diagnostic operations of joint(s) "
            f"{', '.join(meta['segments'])}: "
            + ", ".join(f"{c} {n}" for c, n in counts.items())
            + f"; {operations.n_samples} samples x {len(operations.channels)} channels"
        ),
    }


def _check_current(cfg: Any) -> None:
    _check(cfg)
    from robodiag_sim.fleet import check_diagnostic_joints, fleet_settings, task_joints

    fleet_settings(cfg)
    joints = diagnostic_settings(cfg)["joints"]
    if joints is not None:
        check_diagnostic_joints(joints, task_joints(cfg), "acquire.diagnostic.joints")


def current_operations(cfg: Any, ctx: StageContext | None = None) -> Recording:
    """The current robot's diagnostic operations, joint by joint: its healthy commissioning
    operations (role ``reference``: ``fleet.reference`` at ``fleet.reference_start_min``, as
    every fleet unit has them) and ``acquire.diagnostic.current`` operations under ``fault``
    (role ``current``) at ``acquire.start_min``."""
    from robodiag_sim.fleet import fleet_settings, task_joints

    settings = diagnostic_settings(cfg)
    fleet = fleet_settings(cfg)
    joints = settings["joints"] or task_joints(cfg)
    acq = acquire_settings(cfg)
    seed, start = acq.seed, acq.start_min
    parts = []
    for k, joint in enumerate(joints):
        twin, meta = sweep_twin(cfg, [joint])
        faults = build_faults(cfg.get("fault"), twin.robot)
        for role, fl, count, stream, minutes in (
                ("reference", [], fleet["reference"], STREAMS["diagnostic_reference"],
                 fleet["reference_start_min"]),
                ("current", faults, settings["current"], STREAMS["diagnostic_current"], start)):
            rec = simulate_recording(
                twin, cfg.sensors, fl, count, seed, stream + 10 * k, ctx,
                f"{role} diagnostic operations of joint {joint} ({describe(fl)})",
                {"task": meta["task"]}, minutes)
            rec.labels.update({"role": np.full(count, role), "joint": np.full(count, joint),
                               "unit": np.full(count, seed)})
            parts.append(rec)
    rec = Recording.concat(parts)
    rec.meta = {**rec.meta, "joints": list(joints)}
    return rec.validate()


@stage(
    "sim.acquire_diagnostic_current",
    makes={"diagnostic_current": "recording"},
    config=(*SWEEP_KEYS, "acquire.diagnostic", "fault", "fleet"),
    check=_check_current,
)
def acquire_diagnostic_current(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Simulate the diagnostic operation on the current robot (under the configured fault):
    its commissioning operations and the current ones, on each joint to diagnose."""
    current = current_operations(cfg, ctx)
    role = current.labels["role"]
    faults = str(current.labels["fault"][role == "current"][0])
    return {
        "diagnostic_current": current,
        "summary": {"diagnostic_current": int((role == "current").sum()),
                    "diagnostic_reference": int((role == "reference").sum())},
        "text": (
            f"simulated {int((role == 'current').sum())} diagnostic operations of the current "
            f"robot ({faults}) and {int((role == 'reference').sum())} commissioning ones, "
            f"joint(s) {', '.join(map(str, current.meta['joints']))}"
        ),
    }
