"""Stages ``live.feed`` (the twin's stream: healthy cycles, then the fault) and
``live.publish`` (that stream sent over a network transport)."""

from __future__ import annotations

import time
from typing import Any, cast

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag.registry import create_from_config, get_stage, stage
from robodiag_live.settings import monitor_settings
from robodiag_live.stream import PUBLISHER, StreamSpec
from robodiag_live.twin import feed_batches

#: What the pipeline's acquire stage reads besides the fault (passed on unchanged).
ACQUIRE_KEYS = ("robot", "task", "sensors", "acquire", "data")


def healthy_cycles(cfg: Any, count: int, ctx: StageContext) -> Recording | None:
    """`count` healthy cycles from the pipeline's own acquire stage, with ``fault`` none."""
    from omegaconf import OmegaConf

    if count == 0:
        return None
    name = cfg.pipeline.stages.get("acquire")
    if name is None:
        raise ConfigError(f"pipeline '{cfg.pipeline.name}' has no acquire stage for the feed")
    acquire = get_stage(str(name))
    node: dict[str, Any] = {k: OmegaConf.to_container(cfg[k], resolve=True)
                            for k in ACQUIRE_KEYS if cfg.get(k) is not None}
    node["fault"] = {"faults": []}
    node.setdefault("acquire", {})["cycles"] = count
    sub = OmegaConf.create(node)
    quiet = StageContext(stage="acquire", plugin=str(name), run_dir=ctx.run_dir, quiet=True)
    return acquire.fn({}, OmegaConf.masked_copy(sub, [k for k in acquire.config if k in sub]),
                      quiet)["recordings"]


@stage(
    "live.feed",
    needs={"recordings": "recording"},
    makes={"live_feed": "recording"},
    config=("pipeline", "robot", "task", "sensors", "fault", "acquire", "data", "monitor"),
)
def feed(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """The twin's stream: ``monitor.fault_cycle`` healthy cycles, then the fault's cycles."""
    settings = monitor_settings(cfg.get("monitor"))
    faulty = inputs["recordings"]
    healthy = healthy_cycles(cfg, settings.fault_cycle, ctx)
    parts = [r for r in (healthy, faulty) if r is not None and r.n_cycles]
    rec = Recording.concat(parts) if len(parts) > 1 else parts[0]
    fault = str(faulty.labels["fault"][0]) if faulty.n_cycles else "none"
    return {"live_feed": rec,
            "summary": {"cycles": rec.n_cycles, "fault_cycle": settings.fault_cycle,
                        "fault": fault},
            "text": f"twin feed: {rec.n_cycles} cycles, healthy before cycle "
                    f"{settings.fault_cycle}, then {fault}"}


@stage(
    "live.publish",
    needs={"live_feed": "recording"},
    makes={},
    config=("robot", "live", "monitor"),
    cache=False,
)
def publish(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Send the twin feed over the configured transport (``live=mqtt``), batch by batch, as
    the robot's unit id (``robot.unit``) or, without one, its name."""
    from omegaconf import OmegaConf

    live = cast("dict[str, Any] | None", OmegaConf.to_container(cfg.live, resolve=True)
                if cfg.get("live") else None)
    if not live or "name" not in live:
        raise ConfigError("live: choose the transport to publish on, e.g. live=mqtt")
    rec = inputs["live_feed"]
    robot = str(cfg.robot.get("unit") or cfg.robot.name)  # the asset id the samples carry
    spec = StreamSpec(robot, rec.channel_names, rec.n_samples, float(rec.sample_time))
    source = create_from_config("live_source", live, "live")
    rate = live.get("rate")
    sent = 0
    source.open(spec, PUBLISHER)
    try:
        started = time.perf_counter()
        for batch in feed_batches(rec, spec, int(live.get("batch", 100)),
                                  int(live.get("repeat", 1))):
            if rate:
                wait = started + (batch.t0 + batch.values.shape[0] * batch.dt) / rate \
                    - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
            source.send(batch)
            sent += 1
    finally:
        source.close()
    return {"summary": {"batches": sent, "cycles": rec.n_cycles},
            "text": f"published {rec.n_cycles} cycles in {sent} batches on {live['name']}"}
