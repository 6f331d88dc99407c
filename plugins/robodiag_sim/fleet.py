"""Stage ``sim.acquire_fleet``: diagnostic operations of many twin units (diagnosis training data).

Each unit is one robot of the type, its own manufacturing draw (seed ``fleet.first_seed + u``).
Per unit and per joint the diagnostic operation (the evaluation task's sweep of that one joint,
paper 001 §3.2.1) runs: the unit's healthy commissioning operations (its baseline, role
``reference``), then at every thermal state healthy operations and every fault kind at every
severity factor (role ``train``), and the held-out fault kinds (role ``heldout``: never trained
on, for the ``unknown`` check). One Recording holds them all; per-cycle labels: ``unit``,
``joint``, ``kind`` (``normal`` or a fault kind), ``role``, ``severity_factor``, ``start_min``,
and ``condition`` (``normal`` or ``<kind>_j<joint>``). Units are simulated in
``fleet.workers`` processes.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag.registry import parameters, stage
from robodiag.settings import read_settings
from robodiag_sim import budget
from robodiag_sim.acquire import acquire_settings, build_twin, check_twin_settings, sweep_task
from robodiag_sim.config import check_keys, plain
from robodiag_sim.faults import build_faults
from robodiag_sim.settings import FleetSettings

KIND_KEYS = {"fault", "joints", "scale", "severities"}
#: first stream of the fleet's operations (others: acquire.STREAMS, OPERATIONS_STREAM + k)
FLEET_STREAM = 1000
#: the diagnostic operation's roles in the fleet Recording
ROLES = ("reference", "train", "heldout")


@dataclass(frozen=True)
class Group:
    """Operations of one unit, joint, kind, severity and thermal state."""

    role: str
    kind: str
    joint: int
    factor: float
    start_min: float
    count: int
    faults: tuple[dict[str, Any], ...]
    stream: int


def _number_list(value: Any, where: str, low: float, strict: bool) -> list[float]:
    ok = isinstance(value, list) and value and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
        for v in value)
    if not ok:
        raise ConfigError(f"{where} must be a non-empty list of numbers, got {value!r}")
    bad = [v for v in value if (v <= low if strict else v < low)]
    if bad:
        raise ConfigError(f"{where} must hold numbers {'>' if strict else '>='} {low:g}, "
                          f"got {bad[0]!r}")
    return [float(v) for v in value]


def _count(value: Any, where: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{where} must be an integer >= {low}, got {value!r}")
    return value


def fleet_settings(cfg: Any) -> dict[str, Any]:
    """The ``fleet`` node checked (keys, counts, lists); kinds are checked by `fleet_groups`."""
    values = asdict(read_settings(cfg.get("fleet"), FleetSettings, "fleet"))
    _count(values["units"], "fleet.units", 1)
    _count(values["first_seed"], "fleet.first_seed", 0)
    for key in ("reference", "healthy", "operations"):
        _count(values[key], f"fleet.{key}", 1)
    _count(values["workers"], "fleet.workers", 1)
    values["severities"] = _number_list(values["severities"], "fleet.severities", 0.0, True)
    values["start_min"] = _number_list(values["start_min"], "fleet.start_min", 0.0, False)
    values["reference_start_min"] = _number_list([values["reference_start_min"]],
                                                 "fleet.reference_start_min", 0.0, False)[0]
    for key in ("kinds", "heldout_kinds"):
        if not isinstance(values[key], Mapping):
            raise ConfigError(f"fleet.{key} must be a mapping name -> {{fault, joints, ...}}")
    if not values["kinds"]:
        raise ConfigError("fleet.kinds is empty; the model needs at least one fault kind")
    clash = set(values["kinds"]) & (set(values["heldout_kinds"]) | {"normal", "unknown"})
    if clash:
        raise ConfigError(f"fleet kind name(s) {sorted(clash)} are reserved or both trained "
                          "and held out; rename them")
    return values


def task_joints(cfg: Any) -> list[int]:
    """The joints the evaluation task has a diagnostic operation for."""
    return [int(j) for j in sweep_task(acquire_settings(cfg)).get("joints") or []]


def fleet_joints(cfg: Any, settings: Mapping[str, Any]) -> list[int]:
    """The joints the fleet's diagnostic operations sweep (checked against the task)."""
    own = task_joints(cfg)
    joints = settings["joints"]
    if joints is None:
        return own
    if not isinstance(joints, list) or not joints or not all(
            isinstance(j, int) and not isinstance(j, bool) for j in joints):
        raise ConfigError(f"fleet.joints must be null or a list of joints, got {joints!r}")
    check_diagnostic_joints(joints, own, "fleet.joints")
    return list(joints)


def check_diagnostic_joints(joints: list[int], task_joints: list[int], where: str) -> None:
    """ConfigError for a joint the evaluation task has no diagnostic operation for."""
    missing = [j for j in joints if j not in task_joints]
    if missing:
        raise ConfigError(
            f"{where}: joint {missing[0]} has no diagnostic operation (the evaluation task "
            f"sweeps joints {', '.join(map(str, task_joints))}); choose among those or add "
            "it to acquire.evaluation.task.joints")


def _kind_joints(spec: Any, robot: Any, joints: list[int], own: list[int],
                 where: str) -> list[int]:
    """The swept joints a kind is simulated on (``all``, ``belts`` or a list)."""
    if spec == "all":
        return list(joints)
    if spec == "belts":
        return [j for j in joints if robot.belts[j - 1]]
    if isinstance(spec, list) and all(isinstance(j, int) for j in spec):
        check_diagnostic_joints(spec, own, where)
        return [j for j in joints if j in spec]
    raise ConfigError(f"{where} must be all, belts or a list of joints, got {spec!r}")


def _kind_fault(name: str, spec: Any, joint: int, factor: float, robot: Any,
                where: str) -> dict[str, Any]:
    """One fault config of kind `spec` on `joint` at `factor` x its default severity, checked
    against the fault model."""
    if not isinstance(spec, Mapping) or not isinstance(spec.get("fault"), Mapping):
        raise ConfigError(f"{where} must be {{fault: {{name: <fault>, severity: ...}}, "
                          "joints: ...}}")
    check_keys(spec, KIND_KEYS, where)
    fault = dict(spec["fault"])
    scale = spec.get("scale", ["severity"])
    if not isinstance(scale, list) or not all(isinstance(k, str) for k in scale):
        raise ConfigError(f"{where}.scale must be a list of fault keys, got {scale!r}")
    for key in scale:
        value = fault.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}.scale names '{key}', which its fault has no number for")
        fault[key] = float(value) * factor
    fault_name = str(fault.get("name", ""))
    try:
        accepts_joint = "joint" in parameters("fault", fault_name)
    except Exception:  # noqa: BLE001 - unknown fault name: build_faults names it
        accepts_joint = True
    if accepts_joint and "link" not in fault:
        fault["joint"] = joint
    try:
        build_faults({"faults": [fault]}, robot)
    except ConfigError as exc:
        raise ConfigError(f"{where}: severity factor {factor:g} of kind '{name}' on joint "
                          f"{joint} is beyond the fault model ({exc}); choose factors that "
                          "keep it valid") from None
    return fault


def fleet_groups(cfg: Any, settings: Mapping[str, Any]) -> list[Group]:
    """Every group of operations one unit runs (the same for every unit), checked."""
    from robodiag.robot import load_robot

    robot = load_robot(cfg.robot)
    joints, own = fleet_joints(cfg, settings), task_joints(cfg)
    groups: list[Group] = []

    def add(role: str, kind: str, joint: int, factor: float, start: float, count: int,
            faults: tuple[dict[str, Any], ...]) -> None:
        groups.append(Group(role, kind, joint, factor, start, count, faults,
                            FLEET_STREAM + len(groups)))

    for joint in joints:
        add("reference", "normal", joint, 0.0, settings["reference_start_min"],
            settings["reference"], ())
        for start in settings["start_min"]:
            add("train", "normal", joint, 0.0, start, settings["healthy"], ())
    for role, key in (("train", "kinds"), ("heldout", "heldout_kinds")):
        for name, spec in settings[key].items():
            where = f"fleet.{key}.{name}"
            if not isinstance(spec, Mapping):
                raise ConfigError(f"{where} must be a mapping {{fault, joints, ...}}")
            factors = [1.0] if role == "heldout" else settings["severities"]
            if spec.get("severities") is not None:
                factors = _number_list(spec["severities"], f"{where}.severities", 0.0, True)
            for joint in _kind_joints(spec.get("joints", "all"), robot, joints, own,
                                      f"{where}.joints"):
                for factor in factors:
                    fault = _kind_fault(name, spec, joint, factor, robot, where)
                    for start in settings["start_min"]:
                        add(role, str(name), joint, factor, start, settings["operations"],
                            (fault,))
    return groups


def _check(cfg: Any) -> None:
    settings = fleet_settings(cfg)
    groups = fleet_groups(cfg, settings)
    check_twin_settings(cfg.robot)
    acq = acquire_settings(cfg)
    per_unit = sum(g.count for g in groups)
    task = sweep_task(acq, [groups[0].joint])
    budget.check_simulation(cfg.robot, task, cfg.sensors, acq.max_memory_gb,
                            per_unit * settings["units"], "fleet.units x the operations per unit")


def _simulate_unit(robot_cfg: Any, sensors_cfg: Any, task: dict[str, Any], seed: int,
                   groups: list[Group]) -> Recording:
    """Every group of one unit (robot seed `seed`), as one labelled Recording."""
    from robodiag_sim.acquire import simulate_recording

    parts = []
    twins: dict[int, Any] = {}
    for g in groups:
        if g.joint not in twins:
            twins[g.joint] = build_twin(robot_cfg, {**task, "joints": [g.joint]}, seed)
        twin = twins[g.joint]
        faults = build_faults({"faults": list(g.faults)}, twin.robot)
        rec = simulate_recording(twin, sensors_cfg, faults, g.count, seed, g.stream, None,
                                 g.kind, {"task": str(task.get("name", "evaluation"))},
                                 g.start_min)
        condition = "normal" if g.kind == "normal" else f"{g.kind}_j{g.joint}"
        rec.labels.update({
            "condition": np.full(g.count, condition), "kind": np.full(g.count, g.kind),
            "role": np.full(g.count, g.role), "joint": np.full(g.count, g.joint),
            "unit": np.full(g.count, seed), "severity_factor": np.full(g.count, g.factor),
            "start_min": np.full(g.count, g.start_min),
        })
        parts.append(rec)
    return Recording.concat(parts)


def _unit_job(args: tuple) -> Recording:
    from omegaconf import OmegaConf

    from robodiag.registry import load_plugins

    load_plugins()
    robot_cfg, sensors_cfg, task, seed, groups = args
    return _simulate_unit(OmegaConf.create(robot_cfg), OmegaConf.create(sensors_cfg), task,
                          seed, groups)


def simulate_fleet(cfg: Any, seeds: list[int], groups: list[Group], workers: int,
                   ctx: StageContext | None = None) -> Recording:
    """The operations of units `seeds` (each its own robot draw), `workers` processes."""
    task = sweep_task(acquire_settings(cfg))
    jobs = [(plain(cfg.robot), plain(cfg.sensors), task, seed, groups) for seed in seeds]
    workers = max(1, min(workers, len(jobs), os.cpu_count() or 1))
    label = f"fleet units ({workers} process{'es' if workers > 1 else ''})"
    if workers == 1:
        items = ctx.progress(jobs, len(jobs), label) if ctx else jobs
        parts = [_unit_job(job) for job in items]
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(workers, mp_context=mp.get_context("fork")) as pool:
            results = pool.map(_unit_job, jobs)
            parts = list(ctx.progress(results, len(jobs), label) if ctx else results)
    rec = Recording.concat(parts)
    rec.meta = {**rec.meta, "faults": [], "units": list(seeds), "source": "sim"}
    return rec.validate()


@stage(
    "sim.acquire_fleet",
    makes={"fleet_operations": "recording"},
    config=("robot", "sensors", "acquire", "fleet"),
    check=_check,
    fleet_wide=True,
)
def acquire_fleet(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Simulate the diagnostic operations of every fleet unit (diagnosis training data)."""
    settings = fleet_settings(cfg)
    groups = fleet_groups(cfg, settings)
    seeds = [settings["first_seed"] + u for u in range(settings["units"])]
    rec = simulate_fleet(cfg, seeds, groups, settings["workers"], ctx)
    roles = {r: int((rec.labels["role"] == r).sum()) for r in ROLES}
    kinds = sorted(set(rec.labels["kind"][rec.labels["role"] == "train"].tolist()))
    return {
        "fleet_operations": rec,
        "metrics": {"operations": float(rec.n_cycles), "units": float(len(seeds))},
        "summary": {"operations": rec.n_cycles, "units": len(seeds), "roles": roles},
        "text": (f"simulated {rec.n_cycles} diagnostic operations of {len(seeds)} units "
                 f"(seeds {seeds[0]}-{seeds[-1]}), joints "
                 f"{', '.join(map(str, sorted(set(rec.labels['joint'].tolist()))))}: "
                 f"{roles['reference']} commissioning, {roles['train']} of "
                 f"{', '.join(kinds)} at severity factors "
                 f"{', '.join(f'{s:g}' for s in settings['severities'])} and "
                 f"{len(settings['start_min'])} thermal states, {roles['heldout']} of held-out "
                 f"kinds {', '.join(settings['heldout_kinds']) or 'none'}"),
    }
