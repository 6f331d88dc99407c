"""Stages ``sim.acquire`` and ``sim.acquire_evaluation``: labelled Recordings from the twin.

``sim.acquire`` makes ``reference`` (``acquire.reference_cycles`` healthy cycles) and
``recordings`` (``acquire.cycles`` cycles under the configured ``fault``), or loads both from
``acquire.path`` (an NPZ written by ``Recording.save``; cycles labelled ``normal`` become the
reference). Per-cycle random generators come from ``acquire.seed`` and a stream number per
artifact, so runs are reproducible and another seed gives held-out cycles.

``sim.acquire_evaluation`` makes ``eval_original`` (``acquire.evaluation.original`` healthy
operations) and ``eval_current`` (``acquire.evaluation.current`` operations under ``fault``)
of the evaluation task ``acquire.evaluation.task`` (type ``joint_sweep``). Layout: one cycle =
one evaluation operation that sweeps each joint of ``acquire.evaluation.joints`` in turn
(out at constant speed and back, the others locked); channels are those of ``sensors``
(``q_cmd_i``, ``q_fb_i``, ``qd_cmd_i``, ``qd_fb_i``, ``tau_fb_i``, ``acc_z``...);
``meta["segments"]`` maps each swept joint (str, 1-based) to ``[first, end)`` sample indices
of its own part of the operation. The diagnostic operations of ``robodiag_sim.diagnostic`` are
the same sweep (``sweep_task``, ``sweep_twin``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.registry import stage
from robodiag.robot import controller_gains, load_robot
from robodiag.robot.motion import task_samples
from robodiag.settings import read_settings
from robodiag_sim import budget
from robodiag_sim.config import plain
from robodiag_sim.faults import Fault, build_faults, describe
from robodiag_sim.sensors import channel_plan, measure
from robodiag_sim.settings import AcquireSettings, TwinSettings, twin_settings
from robodiag_sim.twin import Twin
from robodiag_sim.variation import Variation

STREAMS = {"reference": 0, "recordings": 1, "eval_original": 2, "eval_current": 3,
           "diagnostic_current": 4, "diagnostic_reference": 5}
#: class k of the diagnostic operations uses stream OPERATIONS_STREAM + k
OPERATIONS_STREAM = 100


def checked_acquire(node: Any) -> AcquireSettings:
    """``acquire`` (a config node, a mapping or settings) as typed settings, values checked.

    Keys and types are checked by the core's reader; a single joint given to
    ``acquire.diagnostic.joints`` (a detection follow-up names one) becomes a list.
    """
    values = plain(node)
    if isinstance(values, Mapping):
        diag = values.get("diagnostic")
        if isinstance(diag, Mapping) and isinstance(diag.get("joints"), int) and not isinstance(
                diag["joints"], bool):
            values = {**values, "diagnostic": {**diag, "joints": [diag["joints"]]}}
    acq = read_settings(values, AcquireSettings, "acquire")
    _at_least(acq.seed, "acquire.seed", 0)
    _at_least(acq.cycles, "acquire.cycles", 1)
    _at_least(acq.reference_cycles, "acquire.reference_cycles", 1)
    _at_least(acq.evaluation.original, "acquire.evaluation.original", 1)
    _at_least(acq.evaluation.current, "acquire.evaluation.current", 1)
    _minutes(acq.start_min, "acquire.start_min")
    _minutes(acq.evaluation.start_min, "acquire.evaluation.start_min")
    if acq.max_memory_gb is not None and not acq.max_memory_gb > 0:
        raise ConfigError(f"acquire.max_memory_gb must be a number > 0 (GiB), got "
                          f"{acq.max_memory_gb!r}")
    return acq


def acquire_settings(cfg: Any) -> AcquireSettings:
    """The ``acquire`` group of the composed config `cfg`, typed and checked."""
    return checked_acquire(cfg.get("acquire"))


def acquire_seed(acquire: Any) -> int:
    """``acquire.seed``: the robot unit every recording of the config is simulated on."""
    return checked_acquire(acquire).seed


def _at_least(value: int, where: str, low: int) -> None:
    if value < low:
        raise ConfigError(f"{where} must be an integer >= {low}, got {value!r}")


def _minutes(value: float, where: str) -> None:
    if not 0 <= value < 1e7:
        raise ConfigError(f"{where} must be a number of minutes in [0, 1e7), got {value!r}")


def cycle_rngs(seed: int, stream: int, count: int) -> tuple[list[np.random.Generator], np.ndarray]:
    """Independent generators of `count` cycles of one stream, and their integer seed labels."""
    seqs = [np.random.SeedSequence(seed, spawn_key=(stream, i)) for i in range(count)]
    labels = np.array([int(s.generate_state(1, np.uint32)[0]) for s in seqs], dtype=np.int64)
    return [np.random.default_rng(s) for s in seqs], labels


#: the sections of ``robot.twin`` `Variation.from_config` reads (and checks) itself
VARIATION_KEYS = ("robot_spread", "drift", "per_cycle", "torque_ripple")


def check_twin_settings(robot_cfg: Any) -> tuple[Variation, float]:
    """``robot.twin``'s keys, its variation model and its physics step (s), of the robot config
    node, checked before anything runs."""
    twin_cfg = dict(plain((robot_cfg or {}).get("twin")) or {})
    twin = read_settings({k: v for k, v in twin_cfg.items() if k not in VARIATION_KEYS},
                         TwinSettings, "robot.twin")
    variation = Variation.from_config(twin_cfg)
    step = twin.timestep
    if variation.per_cycle.timing_jitter > step / 3:
        raise ConfigError(
            f"robot.twin.per_cycle.timing_jitter {variation.per_cycle.timing_jitter:g} s is more "
            f"than a third of the physics step {step:g} s; the twin interpolates between "
            "neighbouring steps only: use a smaller jitter or robot.twin.timestep"
        )
    return variation, step


def build_twin(robot_cfg: Any, task_cfg: Any, seed: int = 0) -> Twin:
    """Twin of the composed robot and task config nodes; `seed` chooses the robot unit (its
    manufacturing draw)."""
    robot = load_robot(robot_cfg)
    if task_cfg is None:
        raise ConfigError(
            "no task configured; the robot config selects one (e.g. task=delta_pick_place)"
        )
    variation, timestep = check_twin_settings(robot.config)
    return Twin(
        robot,
        task_cfg,
        controller_gains(robot),
        timestep,
        variation,
        seed,
        twin_settings(robot.config).torque_noise,
    )


def simulate_recording(
    twin: Twin,
    sensors_cfg: Any,
    faults: list[Fault],
    count: int,
    seed: int,
    stream: int,
    ctx: StageContext | None = None,
    description: str = "cycles",
    meta: dict[str, Any] | None = None,
    start_min: float | None = None,
) -> Recording:
    """Simulate `count` cycles under `faults`, back to back from `start_min` minutes of
    operation (None: the default of ``acquire.start_min``), and measure them into a labelled
    Recording."""
    if start_min is None:
        start_min = AcquireSettings().start_min
    plan_ = channel_plan(sensors_cfg, twin.robot, twin.sample_time)
    rngs, labels = cycle_rngs(seed, stream, count)
    progress = (lambda items: ctx.progress(items, count, description)) if ctx else None
    signals = twin.run(faults, rngs, progress, start_min=start_min)
    data = np.empty((count, len(signals.t), len(plan_)))
    values = measure(signals, plan_, rngs, out=data)
    columns = dict(values)
    t = signals.t
    for f in faults:
        f.corrupt(values, t, rngs)
    for k, c in enumerate(plan_):  # a fault that replaced a channel instead of writing into it
        name = c["spec"].name
        if values[name] is not columns[name]:
            data[:, :, k] = values[name]
    comps = sorted({f.component() for f in faults})
    truth = np.zeros((count, len(t), len(comps)), dtype=bool)
    for f in faults:
        truth[:, :, comps.index(f.component())] |= f.active(t)[None, :]
    severity = max((float(f.severity) for f in faults), default=0.0)
    rec = Recording(
        data=data,
        channels=tuple(c["spec"] for c in plan_),
        sample_time=twin.sample_time,
        labels={
            "condition": np.full(count, "fault" if faults else "normal"),
            "fault": np.full(count, describe(faults)),
            "severity": np.full(count, severity),
            "seed": labels,
        },
        truth=truth,
        truth_components=tuple(comps),
        meta={
            "robot": twin.robot.name,
            "source": "sim",
            "physics_step": twin.timestep,
            "start_min": start_min,
            "faults": [
                {
                    "name": getattr(f, "registered_name", ""),
                    **{k: v for k, v in vars(f).items() if not k.endswith("_")},
                }
                for f in faults
            ],
            **(meta or {}),
        },
    )
    return rec.validate()


def load_recording(
    path: str, sensors_cfg: Any, robot_cfg: Any, sample_time: float | None
) -> Recording:
    """A Recording file checked against the configured sensors (every channel present)."""
    rec = Recording.load(path)
    robot = load_robot(robot_cfg)
    wanted = [
        c["spec"].name for c in channel_plan(sensors_cfg, robot, sample_time or rec.sample_time)
    ]
    missing = [n for n in wanted if not rec.has(n)]
    if missing:
        raise DataError(
            f"recording '{path}' lacks channel(s) {', '.join(missing)} that sensors configures; "
            f"it has: {', '.join(rec.channel_names)}"
        )
    if sample_time is not None and abs(rec.sample_time - sample_time) > 1e-9:
        raise DataError(
            f"recording '{path}' is sampled at {rec.sample_time} s, the task at {sample_time} s"
        )
    return rec.select_channels(wanted).validate()


def _sources(cfg: Any) -> list[str]:
    """The recording file sim.acquire loads instead of simulating, if any."""
    path = acquire_settings(cfg).path
    return [path] if path else []


def _check_acquire(cfg: Any) -> None:
    """Before any stage: the recording file is a regular file, or the faults fit the robot
    and the simulation fits memory."""
    acq = acquire_settings(cfg)
    if acq.path:
        budget.check_file(acq.path, acq.max_memory_gb)
        return
    if cfg.get("task") is None:
        return  # the stage reports the missing task
    build_faults(cfg.get("fault"), load_robot(cfg.robot))  # e.g. a joint the robot lacks
    cycles = acq.reference_cycles + acq.cycles
    budget.check_simulation(cfg.robot, cfg.task, cfg.sensors, acq.max_memory_gb, cycles,
                            "acquire.cycles + acquire.reference_cycles")
    check_twin_settings(cfg.robot)


def _check_evaluation(cfg: Any) -> None:
    """Before any stage: the evaluation operations' simulation fits memory."""
    acq = acquire_settings(cfg)
    ev = acq.evaluation
    if ev.task is None:
        return  # the stage reports the missing evaluation task
    check_twin_settings(cfg.robot)
    cycles = ev.original + ev.current
    task = asdict(ev.task)
    if ev.joints is not None:
        task["joints"] = list(ev.joints)
    budget.check_simulation(cfg.robot, task, cfg.sensors, acq.max_memory_gb, cycles,
                            "acquire.evaluation.original + acquire.evaluation.current")


@stage(
    "sim.acquire",
    makes={"reference": "recording", "recordings": "recording"},
    config=("robot", "task", "sensors", "fault", "acquire"),
    sources=_sources,
    check=_check_acquire,
)
def acquire(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Simulate (or load) normal reference cycles and cycles under the configured fault."""
    acq = acquire_settings(cfg)
    if acq.path:
        dt = task_samples(cfg.task)[1] if cfg.get("task") is not None else None
        rec = load_recording(acq.path, cfg.sensors, cfg.robot, dt)
        normal = np.asarray(rec.labels["condition"]) == "normal"
        if not normal.any():
            raise DataError(
                f"recording '{acq.path}' has no cycle labelled 'normal' for the reference"
            )
        reference, recordings = rec.select_cycles(np.flatnonzero(normal)), rec
        text = f"loaded {rec.n_cycles} cycles from {acq.path} ({int(normal.sum())} normal)"
    else:
        seed = acq.seed
        twin = build_twin(cfg.robot, cfg.task, seed)
        faults = build_faults(cfg.get("fault"), twin.robot)
        task_name = str(cfg.task.get("name", "task"))
        meta = {"task": task_name}
        reference = simulate_recording(
            twin,
            cfg.sensors,
            [],
            acq.reference_cycles,
            seed,
            STREAMS["reference"],
            ctx,
            "reference cycles",
            meta,
            acq.start_min,
        )
        recordings = simulate_recording(
            twin,
            cfg.sensors,
            faults,
            acq.cycles,
            seed,
            STREAMS["recordings"],
            ctx,
            f"cycles ({describe(faults)})",
            meta,
            recordings_start(acq, twin),
        )
        text = (
            f"simulated {reference.n_cycles} normal + {recordings.n_cycles} cycles "
            f"({describe(faults)}) of {recordings.n_samples} samples x "
            f"{len(recordings.channels)} channels at {recordings.sample_time * 1000:g} ms"
        )
    return {
        "reference": reference,
        "recordings": recordings,
        "metrics": {
            "reference_cycles": float(reference.n_cycles),
            "cycles": float(recordings.n_cycles),
        },
        "summary": {
            "cycles": recordings.n_cycles,
            "reference_cycles": reference.n_cycles,
            "samples": recordings.n_samples,
            "channels": len(recordings.channels),
        },
        "tags": {"scenario": str(recordings.labels["fault"][0]) if recordings.n_cycles else "",
                 "seed": str(acq.seed)},
        "text": text,
    }


def start_minutes(acquire: Any) -> float:
    """``acquire.start_min``, checked: minutes of operation at the first reference cycle."""
    return checked_acquire(acquire).start_min


def recordings_start(acquire: Any, twin: Twin) -> float:
    """Minutes of operation at the first cycle after the reference (``acquire.start_min`` +
    ``acquire.reference_cycles`` cycles): the cycles under ``fault`` follow it."""
    acq = checked_acquire(acquire)
    return acq.start_min + acq.reference_cycles * twin.cycle_minutes


def sweep_task(acq: AcquireSettings, joints: Any = None) -> dict[str, Any]:
    """The joint-sweep operation of ``acquire.evaluation.task`` (paper 001 §3.2.1), checked.

    The health evaluation operation and the diagnostic operation are the same motion; `joints`
    (a list, or None for the task's own) chooses the joints swept in turn.
    """
    if acq.evaluation.task is None:
        raise ConfigError(
            "acquire.evaluation.task is missing; the robot config must add an evaluation task "
            "(e.g. '- /task@acquire.evaluation.task: delta_evaluation' in its defaults)"
        )
    task = asdict(acq.evaluation.task)
    if task.get("type") != "joint_sweep":
        raise ConfigError("acquire.evaluation.task.type must be joint_sweep (one joint at a time)")
    if joints is not None:
        task["joints"] = list(joints)
    return task


def sweep_twin(cfg: Any, joints: Any) -> tuple[Twin, dict[str, Any]]:
    """Twin running the sweep operation, and the Recording meta (task name, segments)."""
    acq = acquire_settings(cfg)
    task = sweep_task(acq, joints)
    twin = build_twin(cfg.robot, task, acq.seed)
    segments = {str(j): [int(a), int(b)] for j, (a, b) in twin.traj.segments.items()}
    return twin, {"task": str(task.get("name", "evaluation")), "segments": segments}


@stage(
    "sim.acquire_evaluation",
    makes={"eval_original": "recording", "eval_current": "recording"},
    config=("robot", "sensors", "fault", "acquire"),
    check=_check_evaluation,
)
def acquire_evaluation(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Simulate the evaluation operation: healthy originals and current ones under the fault."""
    acq = acquire_settings(cfg)
    ev = acq.evaluation
    sweep_task(acq)
    twin, meta = sweep_twin(cfg, ev.joints)
    faults = build_faults(cfg.get("fault"), twin.robot)
    seed = acq.seed
    segments = meta["segments"]
    start = ev.start_min
    original = simulate_recording(
        twin,
        cfg.sensors,
        [],
        ev.original,
        seed,
        STREAMS["eval_original"],
        ctx,
        "original evaluation operations",
        meta,
        start,
    )
    current = simulate_recording(
        twin,
        cfg.sensors,
        faults,
        ev.current,
        seed,
        STREAMS["eval_current"],
        ctx,
        f"current evaluation operations ({describe(faults)})",
        meta,
        start,
    )
    return {
        "eval_original": original,
        "eval_current": current,
        "summary": {"eval_original": original.n_cycles, "eval_current": current.n_cycles},
        "text": (
            f"simulated {original.n_cycles} original + {current.n_cycles} current evaluation "
            f"operations ({describe(faults)}), joints {', '.join(segments)}"
        ),
    }
