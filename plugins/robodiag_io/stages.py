"""Stages ``io.acquire`` and ``io.operations``: real logs into the pipelines' artifacts.

``io.acquire`` makes ``reference`` (the runs of the ``data.normal`` classes) and
``recordings`` (``data.recordings``: ``others``, the runs of the other classes, by default;
``all``; or a list of class names), the artifacts ``sim.acquire`` makes, so the spc
pipeline's baseline and detect run on real data. ``io.operations`` makes ``operations``: every
labelled run, its class in ``labels["condition"]``, for the diagnosis wing (train/evaluate).
Both read the source chosen by ``data=`` (a registered ``source``, its channel map in
``conf/data/``) and report gaps and duplicated time stamps in their summary and text.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.plain import as_dict
from robodiag.recording import Recording
from robodiag.registry import create_from_config, names, stage
from robodiag_io.assemble import Report
from robodiag_io.sanity import robot_joint_limits
from robodiag_io.standins import reference_command

#: Fewest normal cycles a reference needs (every baseline fits a spread).
MIN_REFERENCE_CYCLES = 2


def data_node(cfg: Any) -> dict[str, Any]:
    """The composed ``data`` node: the source's name and parameters."""
    from omegaconf import DictConfig

    node = cfg.get("data") if cfg is not None else None
    if node is None:
        raise ConfigError(
            f"no data source configured: choose one with data=<map> (conf/data/) or give "
            f"data.name ({', '.join(names('source'))}) and its channel map"
        )
    plain = as_dict(node) if isinstance(node, DictConfig) else node
    if not isinstance(plain, Mapping):
        raise ConfigError("data must be a mapping {name: <source>, channels: [...], ...}")
    return dict(plain)


def build_source(cfg: Any) -> Any:
    """The configured source component (no I/O yet)."""
    return create_from_config("source", data_node(cfg), "'data'")


def _check(cfg: Any) -> None:
    sel = build_source(cfg).recordings
    if not (sel in ("others", "all") or (isinstance(sel, list) and sel)):
        raise ConfigError(f"data.recordings {sel!r} must be 'others', 'all' or a list of classes")


def _files(cfg: Any) -> list[str]:
    try:
        return build_source(cfg).files()
    except ConfigError:
        return []  # the stage's check reports it


def check_robot(rec: Recording, robot: Any) -> None:
    """DataError unless the Recording has the robot's channels and only its classes."""
    if robot is None or not hasattr(robot, "get"):
        return
    name = robot.get("name", "robot")
    wanted = list(robot.get("channels") or [])
    missing = [c for c in wanted if not rec.has(c)]
    if missing:
        raise DataError(
            f"{rec.meta.get('source')}: robot '{name}' lists channel(s) {', '.join(missing)} "
            f"that the data map does not make; it makes: {', '.join(rec.channel_names)}"
        )
    classes = list(robot.get("classes") or [])
    if classes:
        extra = sorted(set(np.asarray(rec.labels["condition"]).tolist()) - set(classes))
        if extra:
            raise DataError(
                f"{rec.meta.get('source')}: class(es) {', '.join(extra)} are not among robot "
                f"'{name}'s classes ({', '.join(classes)}); add them to robot.classes"
            )


def read_source(cfg: Any, ctx: StageContext) -> tuple[Recording, Report]:
    source = build_source(cfg)
    source.joint_limits_ = robot_joint_limits(cfg.get("robot"))
    rec, report = source.read()
    if getattr(source, "stand_ins_", {}).get("q_cmd") == "reference":
        normal = np.asarray(rec.labels["fault"]) == "none"
        if normal.any():
            rec = reference_command(rec, normal)
            ctx.log("q_cmd stand-in: the normal cycles' aligned mean measured motion")
    if getattr(source, "stand_ins_", {}).get("tau_fb") == "current":
        ctx.log("tau_fb stand-in: motor current x torque constant")
        rec.meta["stand_ins"] = {**rec.meta.get("stand_ins", {}),
                                 "tau_fb": "motor current x torque constant"}
    check_robot(rec, cfg.get("robot"))
    robot = cfg.get("robot")
    if robot is not None and hasattr(robot, "get") and robot.get("name"):
        rec.meta["robot"] = str(robot.get("name"))
    ctx.log(report.text())
    return rec, report


def _classes(rec: Recording) -> dict[str, int]:
    values, counts = np.unique(np.asarray(rec.labels["condition"]), return_counts=True)
    return {str(v): int(c) for v, c in zip(values, counts, strict=True)}


@stage(
    "io.acquire",
    makes={"reference": "recording", "recordings": "recording"},
    config=("robot", "data"),
    check=_check,
    sources=_files,
)
def acquire(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Read real logs: normal runs as the reference, the selected runs as the recordings."""
    rec, report = read_source(cfg, ctx)
    normal = np.asarray(rec.labels["fault"]) == "none"
    if not normal.any():
        raise DataError(
            f"{rec.meta.get('source')}: no run of a normal class ({', '.join(_classes(rec))} "
            "found); set data.normal to the class names of normal runs"
        )
    sel = build_source(cfg).recordings
    condition = np.asarray(rec.labels["condition"])
    if sel == "others":
        chosen = ~normal
    elif sel == "all":
        chosen = np.ones(rec.n_cycles, dtype=bool)
    else:
        chosen = np.isin(condition, [str(s) for s in sel])
    if not chosen.any():
        raise DataError(
            f"{rec.meta.get('source')}: data.recordings={sel!r} selects no run; classes: "
            + ", ".join(f"{k} ({v})" for k, v in _classes(rec).items())
        )
    if report.cycles is not None and normal.sum() < MIN_REFERENCE_CYCLES:
        raise DataError(
            f"{rec.meta.get('source')}: data.cycles (by {report.cycles.method}) found "
            f"{int(normal.sum())} reference cycle(s) of the normal classes; at least "
            f"{MIN_REFERENCE_CYCLES} are needed; per run: " + ", ".join(
                f"{k} {v['cycles']} kept of {v['pieces']}" for k, v in report.cycles.runs.items())
            + "; record more normal cycles or loosen data.cycles"
        )
    reference = rec.select_cycles(np.flatnonzero(normal))
    recordings = rec.select_cycles(np.flatnonzero(chosen))
    return {
        "reference": reference,
        "recordings": recordings,
        "metrics": {"reference_cycles": float(reference.n_cycles),
                    "cycles": float(recordings.n_cycles), "gaps": float(report.gaps),
                    "duplicated_timestamps": float(report.duplicates)},
        "summary": {"cycles": recordings.n_cycles, "reference_cycles": reference.n_cycles,
                    "samples": rec.n_samples, "channels": len(rec.channels),
                    "classes": _classes(rec), **report.summary()},
        "text": (
            f"read {rec.n_cycles} runs from {rec.meta.get('source')}: {reference.n_cycles} "
            f"normal as the reference, {recordings.n_cycles} as the recordings "
            f"({', '.join(sorted(set(condition[chosen].tolist())))}); {report.text()}"
        ),
    }


@stage(
    "io.operations",
    makes={"operations": "recording"},
    config=("robot", "data"),
    check=_check,
    sources=_files,
)
def operations(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Read real logs as labelled operations (class in labels['condition']) for diagnosis."""
    rec, report = read_source(cfg, ctx)
    classes = _classes(rec)
    return {
        "operations": rec,
        "metrics": {"operations": float(rec.n_cycles), "classes": float(len(classes)),
                    "gaps": float(report.gaps)},
        "summary": {"operations": rec.n_cycles, "classes": classes, "samples": rec.n_samples,
                    "channels": len(rec.channels), **report.summary()},
        "text": (
            f"read {rec.n_cycles} labelled operations from {rec.meta.get('source')}: "
            + ", ".join(f"{k} {v}" for k, v in classes.items()) + f"; {report.text()}"
        ),
    }
