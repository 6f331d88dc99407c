"""Stage ``spc.monitor``: the resident monitor; each cycle judged as it completes by
`CycleJudge` (``spc.detect``'s code), an alarm diagnosed in the same process."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, cast

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.recording import ChannelSpec, Recording
from robodiag.registry import create, create_from_config, get_stage, stage
from robodiag_spc.model import from_bundle
from robodiag_spc.resident import make_resident
from robodiag_spc.settings import parse_settings
from robodiag_spc.stages import _component_nodes, robot_name
from robodiag_spc.streaming import CycleJudge
from robodiag_spc.units import stored_baseline, unit_list


def channel_specs(names: list[str], feed: Recording | None) -> tuple[ChannelSpec, ...]:
    """Specs of the stream's channels: the feed's own, else from the names (``q_fb_5``)."""
    if feed is not None:
        return tuple(feed.channels[feed.index(n)] for n in names)
    out = []
    for name in names:
        head, _, tail = name.rpartition("_")
        joint = int(tail) if tail.isdigit() else None
        out.append(ChannelSpec(name, head if joint is not None else name, joint))
    return tuple(out)


class CachedModels:
    """The run's model registry, each model loaded once for the session and made resident
    (`make_resident`: its forests predict without per-tree dispatch)."""

    def __init__(self, models: Any) -> None:
        self.models = models
        self.loaded: dict[tuple, Any] = {}

    def load_model(self, name: str, alias: str | None = None, version: int | None = None
                   ) -> tuple[Any, dict[str, Any]]:
        key = (name, alias, version)
        if key not in self.loaded:
            estimator, info = self.models.load_model(name, alias, version)
            make_resident(estimator)
            self.loaded[key] = estimator, info
        return self.loaded[key]


def diagnoser(cfg: Any, inputs: dict, ctx: StageContext) -> Any:
    """The pipeline's diagnose stage bound to the trained model, loaded once (a first
    diagnosis at start-up loads it); None when the pipeline has no diagnosis."""
    from omegaconf import OmegaConf

    if "ml_model" not in inputs or cfg.get("pipeline") is None:
        return None
    name = cfg.pipeline.stages.get("diagnose")
    if name is None:
        return None
    definition = get_stage(str(name))
    sub = OmegaConf.masked_copy(cfg, [k for k in definition.config if k in cfg])
    quiet = StageContext(stage="diagnose", plugin=str(name), run_dir=ctx.run_dir, quiet=True,
                         models=CachedModels(ctx.models))
    needed = {k: inputs[k] if k in inputs else _made_alone(k, cfg, quiet)
              for k in definition.needs}

    def diagnose(verdict: dict) -> dict:
        out = definition.fn(needed, sub, quiet)["summary"]
        confidence = out.get("diagnosis_confidence")
        return {"diagnosis": out.get("diagnosis"),
                "confidence": None if confidence is None else round(float(confidence), 4)}

    diagnose({})  # loads the model and the features once, before the first cycle
    return diagnose


def _made_alone(artifact: str, cfg: Any, ctx: StageContext) -> Any:
    """`artifact` made by the pipeline stage that makes it from config alone (no inputs), e.g.
    the registered-model look-up of the diagnosis: run once, at start-up."""
    from omegaconf import OmegaConf

    for name in cfg.pipeline.stages.values():
        maker = get_stage(str(name))
        if artifact in maker.makes and not maker.needs:
            sub = OmegaConf.masked_copy(cfg, [k for k in maker.config if k in cfg])
            return maker.fn({}, sub, ctx)[artifact]
    raise ConfigError(f"monitor: the diagnosis needs '{artifact}', which no stage of pipeline "
                      f"'{cfg.pipeline.get('name')}' makes from config alone")


def cycle_verdict(model: Any, rules: Any, settings: Any, specs: tuple[ChannelSpec, ...],
                  robot: str) -> Any:
    """The verdict of one streamed cycle against `model` (one robot's baseline), by
    `CycleJudge` (``spc.detect``'s code, its chart state carried from cycle to cycle)."""
    judge = CycleJudge(model, rules, settings)

    def verdict(cycle: Any) -> dict:
        rec = Recording(cycle.values[None], specs, model.sample_time, meta={"robot": robot})
        out = judge.judge(rec, cycle.cycle)
        row = out["row"]
        alarmed = bool(out["alarms"])
        first = out["alarms"][0] if alarmed else None
        return {"robot": robot, "cycle": cycle.cycle,
                "verdict": "alarm" if alarmed else "normal",
                "joint": row["top_joint"] or None,
                "source": row["alarm"] or None,
                "detail": "" if first is None else f"{first['source']} "
                f"(count {first['count']} > {first['threshold']})",
                "metrics": {k: float(row[k]) for k in ("t2_beyond", "spe_beyond", "mpca_t2",
                                                       "mpca_spe", "mpca_cusum")},
                "row": row}

    return verdict


def unit_verdicts(baselines: dict[str, Any], rules: Any, settings: Any,
                  specs: tuple[ChannelSpec, ...], robot: str) -> Any:
    """One verdict function for several units (unit id -> its own baseline bundle): each
    cycle judged against its unit's baseline, with its unit's chart state."""
    models = {unit: from_bundle(b) for unit, b in baselines.items()}
    first = next(iter(models.values()))
    for unit, model in models.items():
        if list(model.preprocess.input_channels_) != list(first.preprocess.input_channels_) \
                or model.n_samples != first.n_samples \
                or float(model.sample_time) != float(first.sample_time):
            raise ConfigError(f"monitor.units: unit '{unit}''s baseline reads other channels, "
                              "cycle length or sampling than the others; one monitor watches "
                              "units of one type and task")
    judges = {unit: cycle_verdict(m, rules, settings, specs, robot) for unit, m in models.items()}
    return lambda cycle: judges[cycle.robot](cycle)


@stage(
    "spc.monitor",
    needs={"spc_baseline": "spc_baseline", "live_feed": "recording",
           "ml_model": "ml_model", "diagnostic_current": "recording"},
    makes={},
    config=("robot", "preprocess", "projection", "chart", "rules", "spc", "monitor", "live",
            "features", "diagnose", "train", "pipeline"),
    cache=False,
    judges=True,
)
def monitor_stage(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Judge each cycle of a live stream as it completes; diagnose and publish alarms.
    With ``monitor.units``, several units of the robot type on one source, each against its
    own baseline."""
    from omegaconf import OmegaConf

    model = from_bundle(inputs["spc_baseline"])
    nodes = _component_nodes(cfg, "spc.monitor", ("rules",))
    settings = parse_settings(cfg.get("spc"))
    rules = create_from_config("rules", nodes["rules"], "rules")
    feed = inputs.get("live_feed")
    live = cast("dict[str, Any] | None", OmegaConf.to_container(cfg.live, resolve=True)
                if cfg.get("live") else None)
    names = list(model.preprocess.input_channels_)
    specs = channel_specs(names, feed if live and live.get("name") == "twin" else None)
    robot = robot_name(cfg) or model.robot
    units = unit_list(cfg.monitor.get("units") if cfg.get("monitor") else None)
    own = cfg.robot.get("unit") if cfg.get("robot") else None
    if units and live and live.get("name") == "twin":
        raise ConfigError("monitor.units: the twin feed is one unit's; watch several units on "
                          "a plant source (live=mqtt or live=opcua), each publishing as its "
                          "unit id (+stage=publish robot.unit=<id>)")
    if units:
        baselines = {u: inputs["spc_baseline"] if u == own else
                     stored_baseline(ctx, robot, u, Path(ctx.run_dir) / "unit_baselines")
                     for u in units}
        verdict = unit_verdicts(baselines, rules, settings, specs, robot)
    else:
        verdict = cycle_verdict(model, rules, settings, specs, robot)
    t0 = time.perf_counter()
    diagnose = diagnoser(cfg, inputs, ctx)
    if diagnose is not None:
        ctx.log(f"diagnosis model loaded in {time.perf_counter() - t0:.2f} s")
    if diagnose is not None and units:
        diagnose = own_unit_only(diagnose, own)
    session = create("session", "resident", live=live,
                     monitor=OmegaConf.to_container(cfg.monitor, resolve=True)
                     if cfg.get("monitor") else None,
                     robot=str(own or robot), channels=tuple(names),
                     n_samples=model.n_samples, sample_time=float(model.sample_time), feed=feed,
                     units=tuple(units))
    out = session.run(verdict, diagnose or (lambda v: None), ctx)
    out["summary"]["judge"] = settings.judge
    return out


def own_unit_only(diagnose: Any, own: Any) -> Any:
    """The diagnosis for alarms of the unit whose diagnostic operations the run holds
    (``robot.unit``); another unit's alarm is published undiagnosed, saying why."""

    def run(verdict: dict) -> dict:
        if own is not None and verdict.get("unit", own) == own:
            return diagnose(verdict)
        return {"diagnosis": None, "confidence": None,
                "diagnosis_text": f"not diagnosed: the run holds the diagnostic operations of "
                                  f"{'unit ' + str(own) if own else 'no unit'}; diagnose this "
                                  "one with +stage=diagnose robot.unit=<unit>"}

    return run
