"""Stage ``fpde.monitor``: the resident FPDE; each streamed cycle judged, interval by
interval, by `run_fpde` (``fpde.detect``'s engine) as soon as it completes."""

from __future__ import annotations

from typing import Any, cast

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag.registry import create, stage
from robodiag_fpde.engine import run_fpde
from robodiag_fpde.settings import build, fpde_settings
from robodiag_fpde.stages import _check_detect, _robot
from robodiag_fpde.variables import channel_of


class IntervalJudge:
    """The FPDE of ``fpde.detect`` built once: one cycle's per-interval faults and reaction."""

    def __init__(self, bounds: dict[str, Any], cfg: Any) -> None:
        settings = fpde_settings(cfg)
        self.bounds, self.settings = bounds, settings
        self.robot = _robot(cfg)
        self.filter = build("filter", cfg.get("filter"), "filter")
        self.reasoner = build("reasoner", settings.reasoner, "fpde.reasoner")
        self.sensor = build("sensor_check", settings.sensor_check, "fpde.sensor_check")
        self.policy = build("reaction", cfg.get("reaction"), "reaction").fit()

    def judge(self, rec: Recording) -> dict[str, Any]:
        """`run_fpde` on `rec` (its cycles), its fault lists, verdicts and reactions."""
        s = self.settings
        det = run_fpde(rec, self.bounds, self.robot, self.filter, self.reasoner, self.sensor,
                       s.ee_source, s.gripper_windows, s.isolation,
                       s.residual_window)
        det.pop("values")
        det["reactions"] = [self.policy.decide(cyc) for cyc in det["faults"]]
        return det


def stream_channels(bounds: dict[str, Any], feed: Recording | None) -> list[str]:
    """Channels the FPDE reads: end-effector observation (when streamed) and joint feedback."""
    variables = list(bounds["variables"])
    a = len(bounds["axes"])
    joints = [channel_of(v) for v in variables[2 * a:]]
    ee = [channel_of(v) for v in variables[: 2 * a]]
    if feed is None or all(feed.has(c) for c in ee):
        return ee + joints
    return joints


@stage(
    "fpde.monitor",
    needs={"fpde_bounds": "fpde_bounds", "live_feed": "recording"},
    makes={},
    config=("robot", "filter", "fpde", "reaction", "monitor", "live"),
    cache=False,
    judges=True,
    check=_check_detect,
)
def monitor_stage(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Judge each interval of each streamed cycle when the cycle completes; react, publish."""
    from omegaconf import OmegaConf

    if cfg.get("monitor") is not None and cfg.monitor.get("units"):
        raise ConfigError("monitor.units: the fpde monitor watches one robot (its bounds are "
                          "the robot's model); run one monitor per robot")
    bounds = inputs["fpde_bounds"]
    judge = IntervalJudge(bounds, cfg)
    live = cast("dict[str, Any] | None", OmegaConf.to_container(cfg.live, resolve=True)
                if cfg.get("live") else None)
    feed = inputs.get("live_feed") if live and live.get("name") == "twin" else None
    names = stream_channels(bounds, inputs.get("live_feed"))
    specs = tuple(inputs["live_feed"].channels[inputs["live_feed"].index(n)] for n in names)
    robot = str(cfg.robot.name)
    dt = float(bounds["sample_time"])
    n_samples = int(len(bounds["t"]))

    def verdict(cycle: Any) -> dict:
        rec = Recording(cycle.values[None], specs, dt, meta={"robot": robot})
        det = judge.judge(rec)
        faults, reaction = det["faults"][0], det["reactions"][0]
        intervals = [j + 1 for j, f in enumerate(faults) if f]
        found = sorted({c for f in faults for c in f})
        joints = sorted({int(c[1:]) for c in found if c.startswith("J") and c[1:].isdigit()})
        return {"robot": robot, "cycle": cycle.cycle,
                "verdict": "alarm" if intervals else "normal",
                "joint": joints[0] if joints else None,
                "diagnosis": ", ".join(found) or None,
                "intervals": {str(j): faults[j - 1] for j in intervals},
                "reaction": reaction["action"],
                "detail": (f"intervals {','.join(map(str, intervals))}; action "
                           f"{reaction['action']}") if intervals else "",
                "metrics": {"faulty_intervals": float(len(intervals))}}

    session = create("session", "resident", live=live,
                     monitor=OmegaConf.to_container(cfg.monitor, resolve=True)
                     if cfg.get("monitor") else None,
                     robot=str(cfg.robot.get("unit") or robot), channels=tuple(names),
                     n_samples=n_samples,
                     sample_time=dt, feed=feed if feed is not None else None)
    return session.run(verdict, lambda v: None, ctx)
