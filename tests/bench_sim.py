"""Benchmark of the digital twin: 30 delta cycles on one core, against raw MuJoCo.

The reference, measured in the same run: ``mujoco.rollout`` of the twin's own model over the
same precomputed controls and number of steps, without the twin's work around it (models per
segment, controls, sensor interpolation). The ratio is asserted; real-time factors are printed.

Run: pytest tests/bench_sim.py -m benchmark -s
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from omegaconf import OmegaConf

from robodiag.testing import config_file


@pytest.mark.benchmark
def test_bench_delta_30_cycles() -> None:
    from robodiag_sim.acquire import build_twin, cycle_rngs
    from robodiag_sim.faults import build_faults

    robot = OmegaConf.load(config_file("robot", "delta_drv90l")).robot
    task = OmegaConf.load(config_file("task", "delta_pick_place"))
    twin = build_twin(robot, task)
    for label, fault in (("healthy", "none"), ("belt_looseness_j5", "belt_looseness_j5")):
        faults = build_faults(OmegaConf.load(config_file("fault", fault)), twin.robot)
        rngs, _ = cycle_rngs(0, 0, 30)
        twin.run(faults, rngs[:1], start_min=0.0)  # warm-up: imports, first model compile
        walls = []
        for _ in range(3):  # other processes share the cores: report the best and the median
            start = time.perf_counter()
            signals = twin.run(faults, rngs, start_min=0.0)
            walls.append(time.perf_counter() - start)
            assert np.isfinite(signals.tau).all()
        wall, median = min(walls), float(np.median(walls))
        simulated = 30 * twin.samples * twin.sample_time
        load = os.getloadavg()[0]
        print(
            f"\n[bench] delta_drv90l {label}: 30 cycles x {twin.samples * twin.sample_time:.3f} s "
            f"simulated in {wall:.2f} s wall -> {simulated / wall:.0f}x real time "
            f"(median of 3 passes {simulated / median:.0f}x) "
            f"({twin.steps * 30 / wall / 1000:.0f}k physics steps/s, "
            f"step {twin.timestep * 1000:g} ms, "
            f"1 thread, load average {load:.1f})"
        )
        raw = raw_mujoco_seconds(twin, rngs[0], 30)
        print(f"[bench] raw mujoco.rollout, same model and controls: {simulated / raw:.0f}x real "
              f"time; the twin runs at {raw / wall:.2f} of it")
        # the twin's work around the physics costs at most a third of raw MuJoCo's speed
        assert wall <= 1.5 * raw, f"twin {wall:.2f} s > 1.5x raw MuJoCo's {raw:.2f} s"


def raw_mujoco_seconds(twin, rng, cycles: int) -> float:
    """Best of 3 wall seconds of `cycles` raw ``mujoco.rollout`` calls of the twin's healthy
    model over its own controls (the same physics steps as `cycles` twin cycles)."""
    import mujoco
    from mujoco import rollout

    (_, _, params), = list(twin.segments([]))
    m = twin.model(twin.gains, twin.friction_factors(0.0), params, 0.0)
    d = mujoco.MjData(m)
    state = twin.initial_state(m, d, params)
    ctrl = twin.controls([], twin.gains, rng)[None]
    rollout.rollout(m, d, state[None], ctrl)  # warm-up
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(cycles):
            rollout.rollout(m, d, state[None], ctrl)
        best = min(best, time.perf_counter() - start)
    return best


#: Most times the in-process raw rollouts of the same cycles that the acquire command may take
#: (start-up, store and tracking included), and that the stage's simulation alone may take.
ACQUIRE_ROLLOUTS, SIMULATION_ROLLOUTS = 1.5, 1.25


@pytest.fixture(scope="module")
def cli_env(tmp_path_factory) -> dict[str, str]:
    """The environment of the timed commands, as on a user's machine: Python's bytecode cache
    on (in a temporary ``PYTHONPYCACHEPREFIX``, so that the checkout is not written to),
    warmed by one untimed tracked acquire of one cycle, so that no timed command compiles
    the sources it imports."""
    import subprocess
    import sys

    scratch = tmp_path_factory.mktemp("warm")
    env = {k: v for k, v in os.environ.items()
           if k not in ("HYDRA_FULL_ERROR", "PYTHONDONTWRITEBYTECODE")}
    env["PYTHONPYCACHEPREFIX"] = str(scratch / "pycache")
    subprocess.run([sys.executable, "-m", "robodiag", "+robot=delta_drv90l", "+stage=acquire",
                    "acquire.cycles=1", "acquire.reference_cycles=1", "quiet=true",
                    f"tracking.path={scratch / 'mlflow.db'}",
                    f"tracking.artifacts={scratch / 'art'}", f"hydra.run.dir={scratch / 'run'}"],
                   cwd=scratch, env=env, check=True, capture_output=True, timeout=900)
    return env


#: Rounds of the acquire benchmark: each runs the raw rollouts, the stage in process, then the
#: command; each round's own ratios are taken (its measurements within a minute), the least
#: asserted, so that a slower minute of the machine counts once. The stage in process reuses
#: the compiled models the rollouts asked for; the command compiles its own.
ACQUIRE_ROUNDS = 3


@pytest.mark.benchmark
def test_bench_acquire_command_vs_raw_rollouts(tmp_path, cli_env) -> None:
    """``+robot=delta_drv90l +stage=acquire`` through the CLI on a new store, against the raw
    ``mujoco.rollout`` calls of the same cycles (same models, controls and steps) in this
    process, in the same run. CPU time (user + system) of the command against that of the
    rollouts, so that the machine's other processes count less; the ratio of each of
    :data:`ACQUIRE_ROUNDS` rounds taken within that round, the least asserted; wall times
    printed too. The simulation side alone (the stage's function in process, in the same
    rounds) is asserted and printed between them."""
    import resource
    import subprocess
    import sys

    from robodiag_sim.acquire import STREAMS, build_twin, recordings_start, simulate_recording
    from robodiag_sim.acquire import start_minutes as start_of
    from robodiag_sim.faults import build_faults

    from robodiag.testing import compose

    cfg = compose(["+robot=delta_drv90l"])
    acq = OmegaConf.to_container(cfg.acquire)
    seed = int(acq["seed"])
    twin = build_twin(cfg.robot, cfg.task, seed)
    faults = build_faults(cfg.fault, twin.robot)
    plan = [([], int(acq["reference_cycles"]), STREAMS["reference"], start_of(acq)),
            (faults, int(acq["cycles"]), STREAMS["recordings"], recordings_start(acq, twin))]

    def stage_seconds() -> tuple[float, float]:
        cpu0, wall0 = time.process_time(), time.perf_counter()
        for f, count, stream, start in plan:
            simulate_recording(twin, cfg.sensors, f, count, seed, stream, start_min=start)
        return time.process_time() - cpu0, time.perf_counter() - wall0

    raw: list[tuple[float, float]] = []
    stage: list[tuple[float, float]] = []
    cli: list[tuple[float, float]] = []
    for n in range(ACQUIRE_ROUNDS):
        raw.append(rollout_seconds(twin, plan, seed))
        stage.append(stage_seconds())
        store = tmp_path / f"store{n}"
        args = [sys.executable, "-m", "robodiag", "+robot=delta_drv90l", "+stage=acquire",
                f"tracking.path={store / 'mlflow.db'}", f"tracking.artifacts={store / 'art'}",
                f"hydra.run.dir={tmp_path / f'run{n}'}"]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(args, cwd=tmp_path, env=cli_env, check=True, capture_output=True,
                       timeout=900)
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cli.append(((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
                    wall))
    # each round's own ratios (its three measurements taken within a minute); the least of them
    stage_ratios = [st[0] / r[0] for st, r in zip(stage, raw, strict=True)]
    cli_ratios = [c[0] / r[0] for c, r in zip(cli, raw, strict=True)]
    stage_ratio, cli_ratio = min(stage_ratios), min(cli_ratios)
    cycles = sum(count for _, count, _, _ in plan)
    load = os.getloadavg()

    def rounds(values: list[tuple[float, float]]) -> str:
        return ", ".join(f"{cpu:.2f} s CPU ({wall:.2f} s wall)" for cpu, wall in values)

    print(f"\n[bench] delta_drv90l acquire, {cycles} cycles, load average {load[0]:.1f} "
          f"{load[1]:.1f}; {ACQUIRE_ROUNDS} rounds")
    print(f"[bench]   raw mujoco.rollout of the same cycles: {rounds(raw)}")
    print(f"[bench]   the stage's simulation in process: {rounds(stage)}; per round "
          f"{', '.join(f'{x:.2f}' for x in stage_ratios)}x the rollouts")
    print(f"[bench]   the command on a new store: {rounds(cli)}; per round "
          f"{', '.join(f'{x:.2f}' for x in cli_ratios)}x the rollouts (the least asserted "
          f"<= {ACQUIRE_ROLLOUTS}x)")
    # the simulation's own work around the physics (controls, models, sensors, recording)
    assert stage_ratio <= SIMULATION_ROLLOUTS, (
        f"the simulation {stage_ratio:.2f}x the rollouts > {SIMULATION_ROLLOUTS}x in every round")
    assert cli_ratio <= ACQUIRE_ROLLOUTS, (
        f"acquire command {cli_ratio:.2f}x the rollouts > {ACQUIRE_ROLLOUTS}x in every round")


def rollout_seconds(twin, plan, seed: int) -> tuple[float, float]:
    """(CPU, wall) seconds of the raw ``mujoco.rollout`` calls of the cycles of `plan` (faults,
    count, stream, start minutes): each cycle's segment models, initial state and controls
    are built first, outside the timing."""
    import mujoco
    from mujoco import rollout
    from robodiag_sim.acquire import cycle_rngs

    cpu = wall = 0.0
    for faults, count, stream, start in plan:
        rngs, _ = cycle_rngs(seed, stream, count)
        for k, rng in enumerate(rngs):
            fric = twin.friction_factors(start + k * twin.cycle_minutes)
            per_cycle, payload = twin.variation.per_cycle, 0.0  # as Twin.simulate draws them
            if per_cycle.payload > 0 and twin.variant.chain.payload > 0:
                payload = per_cycle.payload * float(rng.standard_normal())
            ctrl = twin.controls(faults, twin.gains, rng)
            parts = [(twin.model(twin.gains, fric, p, payload), a, b)
                     for a, b, p in twin.segments(faults)]
            d = mujoco.MjData(parts[0][0])
            state = twin.initial_state(parts[0][0], d, twin.segments(faults)[0][2])
            for m, a, b in parts:
                c0, w0 = time.process_time(), time.perf_counter()
                states, _ = rollout.rollout(m, d, state[None], ctrl[None, a:b])
                cpu, wall = cpu + time.process_time() - c0, wall + time.perf_counter() - w0
                state = states[0, -1]
    return cpu, wall


@pytest.mark.benchmark
def test_bench_acquire_tracking_cost(tmp_path, cli_env) -> None:
    """``+robot=delta_drv90l +stage=acquire`` through the CLI on a new store, against the same
    command with ``tracking=none`` (same run; best of 2 each): logging the stage's artifacts
    costs no more than writing them once."""
    import subprocess
    import sys

    env = {**cli_env, "ROBODIAG_CACHE": str(tmp_path / "cache")}
    base = [sys.executable, "-m", "robodiag", "+robot=delta_drv90l", "+stage=acquire",
            "quiet=true"]

    def wall(args: list[str]) -> float:
        start = time.perf_counter()
        subprocess.run(args, cwd=tmp_path, env=env, check=True, capture_output=True,
                       timeout=900)
        return time.perf_counter() - start

    # the store template is built once per MLflow version, as on a user's machine
    from robodiag.store_template import ensure_template

    os.environ["ROBODIAG_CACHE"] = env["ROBODIAG_CACHE"]
    try:
        ensure_template()
    finally:
        os.environ.pop("ROBODIAG_CACHE")
    untracked, tracked = [], []
    for n in range(2):
        untracked.append(wall([*base, "tracking=none", f"hydra.run.dir={tmp_path / f'n{n}'}"]))
        store = tmp_path / f"store{n}"
        tracked.append(wall([*base, f"tracking.path={store / 'mlflow.db'}",
                             f"tracking.artifacts={store / 'art'}",
                             f"hydra.run.dir={tmp_path / f't{n}'}"]))
    none, new_store = min(untracked), min(tracked)
    print(f"\n[bench] delta_drv90l acquire, tracking=none {none:.2f} s; on a new store "
          f"{new_store:.2f} s ({new_store / none:.2f}x; load average "
          f"{os.getloadavg()[0]:.1f})")
    assert new_store <= 1.3 * none, (
        f"tracked acquire {new_store:.2f} s > 1.3x its tracking=none run {none:.2f} s")
