"""Seeded random fault scenarios on the twin, for evaluating a detector against ground truth.

Stage ``sim.scenarios`` makes ``scenarios``: a Recording of ``scenarios.count`` cycles of the
robot's task, each cycle with its own random faults (or none), per-sample truth, the fault label
(``labels["fault"]``) and the scenario kind (``labels["kind"]``). The mix of kinds is config
(the ``scenarios`` group, `ScenarioSettings`); the draws within a kind are:

- ``joint``: a servo offset of 3-8 deg on a random joint (70 %), else +1-2 N*m of Coulomb
  friction on the last joint;
- ``link``: a link 8-20 % longer (or shorter, 30 %);
- ``sensor``: an encoder bias 2-5 deg (40 % of them from power-up), drift 2-5 deg/s, stuck, or
  noise 1-3 deg RMS on a random joint;
- ``multiple``: a link fault early in the motion, then a joint fault late in it;
- ``simultaneous``: servo offsets on two different joints with the same onset;
- ``healthy``: no fault.

Onsets are uniform in [onset_min, onset_max] seconds; half of the faults end after 0.3-1.0 s.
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
from robodiag.settings import read_settings
from robodiag_sim.acquire import (
    acquire_seed,
    acquire_settings,
    build_twin,
    recordings_start,
    simulate_recording,
)
from robodiag_sim.faults import build_faults
from robodiag_sim.settings import ScenarioSettings

KINDS = ("healthy", "joint", "link", "sensor", "multiple", "simultaneous")
#: Seed streams of the scenario cycles (apart from sim.acquire's streams 0-3).
STREAM = 5


class ScenarioDraw:
    """Random fault configs of one robot with `n_joints` joints over a motion of `horizon` s."""

    def __init__(self, rng: np.random.Generator, n_joints: int, onset: tuple[float, float]):
        self.rng, self.n, self.onset_range = rng, n_joints, onset

    def onset(self, lo: float | None = None, hi: float | None = None) -> float:
        lo = self.onset_range[0] if lo is None else lo
        hi = self.onset_range[1] if hi is None else hi
        return float(np.round(self.rng.uniform(lo, hi), 3))

    def duration(self) -> float | None:
        return None if self.rng.random() < 0.5 else float(np.round(self.rng.uniform(0.3, 1.0), 3))

    def joint(self) -> dict[str, Any]:
        if self.rng.random() < 0.7:
            return {"name": "servo_offset", "joint": int(self.rng.integers(1, self.n + 1)),
                    "severity": float(self.rng.uniform(3, 8)), "onset": self.onset(),
                    "duration": self.duration()}
        return {"name": "friction", "joint": self.n, "severity": 2.0,
                "coulomb": float(self.rng.uniform(1.0, 2.0)), "onset": self.onset(),
                "duration": self.duration()}

    def link(self) -> dict[str, Any]:
        return {"name": "link_deflection", "link": int(self.rng.integers(1, self.n + 1)),
                "severity": float(self.rng.uniform(0.08, 0.2)),
                "shorten": bool(self.rng.random() < 0.3), "onset": self.onset(),
                "duration": self.duration()}

    def sensor(self) -> dict[str, Any]:
        kind = str(self.rng.choice(["encoder_bias", "encoder_drift", "encoder_stuck",
                                    "encoder_noise"]))
        severity = {"encoder_bias": self.rng.uniform(2, 5), "encoder_drift": self.rng.uniform(2, 5),
                    "encoder_stuck": 1.0, "encoder_noise": self.rng.uniform(1, 3)}[kind]
        power_up = kind == "encoder_bias" and self.rng.random() < 0.4
        return {"name": kind, "joint": int(self.rng.integers(1, self.n + 1)),
                "severity": float(severity), "onset": 0.0 if power_up else self.onset()}

    def faults(self, kind: str) -> list[dict[str, Any]]:
        """The fault configs of one scenario of `kind`."""
        if kind == "healthy":
            return []
        if kind in ("joint", "link", "sensor"):
            return [getattr(self, kind)()]
        lo, hi = self.onset_range
        if kind == "multiple":
            first, second = self.link(), self.joint()
            first["onset"], first["duration"] = self.onset(lo, (lo + hi) / 2 - 0.45), 0.6
            second["onset"], second["duration"] = self.onset((lo + hi) / 2 + 0.55, hi), None
            return [first, second]
        a, b = self.rng.choice(np.arange(1, self.n + 1), size=2, replace=False)
        t0 = self.onset(lo + 0.2, hi - 0.2)
        return [{"name": "servo_offset", "joint": int(j), "severity": float(self.rng.uniform(3, 8)),
                 "onset": t0, "duration": 0.5} for j in (a, b)]


def scenario_settings(node: Any) -> dict[str, Any]:
    """Checked ``scenarios`` settings: count, seed, onset range and the mix of kinds."""
    values = asdict(read_settings(node, ScenarioSettings, "scenarios"))
    count = values["count"]
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ConfigError(f"scenarios.count must be an integer >= 1, got {count!r}")
    mix = dict(values["mix"] or {k: 1.0 for k in KINDS})
    bad = set(mix) - set(KINDS)
    if bad:
        raise ConfigError(f"scenarios.mix has unknown kind(s) {sorted(bad)}; kinds: "
                          f"{', '.join(KINDS)}")
    weights = np.array([float(mix.get(k, 0.0)) for k in KINDS])
    if (weights < 0).any() or weights.sum() <= 0:
        raise ConfigError("scenarios.mix weights must be >= 0 with a positive sum")
    lo, hi = float(values["onset_min"]), float(values["onset_max"])
    if not 0 <= lo < hi:
        raise ConfigError(f"scenarios.onset_min/onset_max must satisfy 0 <= min < max, "
                          f"got {lo}, {hi}")
    return {"count": count, "seed": int(values["seed"]), "onset": (lo, hi),
            "weights": weights / weights.sum()}


def _check(cfg: Any) -> None:
    scenario_settings(cfg.get("scenarios"))


def draw_scenarios(settings: Mapping[str, Any], n_joints: int) -> list[tuple[str, list[dict]]]:
    """(kind, fault configs) of every scenario, reproducible from the seed."""
    rng = np.random.default_rng(settings["seed"])
    draw = ScenarioDraw(rng, n_joints, settings["onset"])
    kinds = rng.choice(KINDS, size=settings["count"], p=settings["weights"])
    return [(str(kind), draw.faults(str(kind))) for kind in kinds]


@stage(
    "sim.scenarios",
    makes={"scenarios": "recording"},
    config=("robot", "task", "sensors", "scenarios", "acquire"),
    check=_check,
)
def scenarios(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Seeded random fault scenarios (healthy, joint, link, sensor, several) with truth."""
    settings = scenario_settings(cfg.get("scenarios"))
    acq = acquire_settings(cfg)
    twin = build_twin(cfg.robot, cfg.task, acquire_seed(acq))  # ref's
    start = recordings_start(acq, twin)  # the scenarios follow the reference
    drawn = draw_scenarios(settings, twin.robot.n_joints)
    cycles = []
    for k, (_kind, faults) in enumerate(ctx.progress(drawn, len(drawn), "scenarios")):
        built = build_faults({"faults": faults}, twin.robot)
        cycles.append(simulate_recording(twin, cfg.sensors, built, 1, settings["seed"] + 1 + k,
                                         STREAM, start_min=start + k * twin.cycle_minutes))
    rec = Recording.concat(cycles)
    rec.labels["kind"] = np.array([kind for kind, _ in drawn])
    counts = {kind: int((rec.labels["kind"] == kind).sum()) for kind in KINDS}
    text = f"{rec.n_cycles} scenarios: " + ", ".join(f"{k} {v}" for k, v in counts.items())
    return {"scenarios": rec, "summary": {"scenarios": rec.n_cycles}, "text": text,
            "metrics": {f"scenarios_{k}": float(v) for k, v in counts.items()}}
