"""Stages ``spc.baseline`` and ``spc.detect`` (paper 001 §3.1)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.registry import create_from_config, stage
from robodiag_spc import report
from robodiag_spc.compare import (
    add_comparison,
    built_from,
    check_group_size,
    compare,
    few_judge,
    loo_alarms,
    loo_contributions,
    reference_bundle,
)
from robodiag_spc.detection import (
    batch_alarms,
    cusum,
    cusum_alarms,
    monitor,
    parse_segments,
    scan,
    segment_alarms,
)
from robodiag_spc.model import _plain, check_compatible, fit_model, from_bundle, to_bundle
from robodiag_spc.settings import parse_settings

NORMAL_FAULTS = {"none", "", "unknown"}


def robot_name(cfg: Any) -> str | None:
    """Robot name of the config: ``robot.name``, or ``robot`` when it is a plain string."""
    node = cfg.get("robot") if hasattr(cfg, "get") else None
    if node is None:
        return None
    if isinstance(node, str):
        return node
    name = node.get("name") if hasattr(node, "get") else None
    return None if name is None else str(name)


def _component_nodes(cfg: Any, stage_name: str, slots: tuple[str, ...]) -> dict[str, Any]:
    nodes = {}
    for slot in slots:
        node = cfg.get(slot) if hasattr(cfg, "get") else None
        if node is None:
            raise ConfigError(
                f"{stage_name}: config '{slot}' is missing; select one, e.g. {slot}="
                + {"preprocess": "spc_channels", "projection": "pca", "chart": "xbar_r",
                   "rules": "nelson"}[slot]
            )
        nodes[slot] = node
    return nodes


@stage(
    "spc.baseline",
    needs={"reference": "recording"},
    makes={"spc_baseline": "spc_baseline"},
    config=("robot", "preprocess", "projection", "chart"),
)
def baseline(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Shift/scale weights, PCA model and time-varying Xbar-R limits from normal cycles."""
    ref = inputs["reference"]
    faults = {str(f) for f in np.asarray(ref.labels.get("fault", [])).tolist()} - NORMAL_FAULTS
    if faults:
        raise DataError(
            f"spc baseline: reference {ref.meta.get('source', 'recording')} has cycles with "
            f"fault(s) {', '.join(sorted(faults))}; the baseline needs normal cycles only"
        )
    nodes = _component_nodes(cfg, "spc.baseline", ("preprocess", "projection", "chart"))
    robot = robot_name(cfg) or str(ref.meta.get("robot", ""))
    check_group_size(ref, nodes["chart"])
    ref, motion = reference_bundle(ref)  # aligned in time to the reference's own motion
    model = fit_model(ref, nodes, robot)
    ratio = model.projection.explained_variance_ratio_
    ctx.log(
        f"{ref.n_cycles} normal cycles x {ref.n_samples} samples, "
        f"{len(model.preprocess.channel_names_)} channels, {model.projection.n_components_} "
        f"component(s): {100 * ratio.sum():.1f} % of the variance"
    )
    bundle = to_bundle(model)
    if motion:
        bundle["motion"] = motion
    return {
        "spc_baseline": bundle,
        "metrics": {
            "reference_cycles": float(ref.n_cycles),
            "explained_variance_ratio": float(ratio.sum()),
            "n_components": float(model.projection.n_components_),
        },
        "summary": {
            "reference_cycles": ref.n_cycles,
            "channels": len(model.preprocess.channel_names_),
            "n_components": model.projection.n_components_,
            "explained_variance_ratio": round(float(ratio.sum()), 4),
            "charts_built_from": built_from(ref, model),
        },
        "text": f"spc baseline: {ref.n_cycles} normal cycles, {model.projection.n_components_} "
        f"PCA component(s) ({100 * ratio.sum():.1f} % of the variance), Xbar-R charts on "
        f"subgroups of {model.chart.n} samples; " + built_from(ref, model),
    }


def _check_detect(cfg: Any) -> None:
    """Settings spc.detect can judge before anything runs."""
    parse_settings(cfg.get("spc"))


@stage(
    "spc.detect",
    needs={"recordings": "recording", "spc_baseline": "spc_baseline"},
    makes={"spc_detection": "spc_detection"},
    config=("robot", "preprocess", "projection", "chart", "rules", "spc"),
    judges=True,
    check=_check_detect,
)
def detect(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Xbar-R values, Nelson-rule counts, T²/SPE, batch T²/SPE and alarms per cycle (sub-task)."""
    model = from_bundle(inputs["spc_baseline"])
    nodes = _component_nodes(cfg, "spc.detect", ("preprocess", "projection", "chart", "rules"))
    for slot in ("preprocess", "projection", "chart"):
        if _plain(nodes[slot]) != model.configs[slot]:
            raise DataError(
                f"spc baseline was built with {slot} {model.configs[slot]}, this run asks for "
                f"{_plain(nodes[slot])}; rebuild the baseline (+stage=baseline force=true)"
            )
    settings = parse_settings(cfg.get("spc"))
    rules = create_from_config("rules", nodes["rules"], "rules")
    rec = inputs["recordings"]
    check_compatible(model, rec, robot_name(cfg))
    motion = inputs["spc_baseline"].get("motion")
    comparison = compare(rec, motion, settings)  # aligned to the reference's motion
    rec = comparison.rec
    differs = comparison.differs()
    few_why, loo = few_judge(rec, motion, model.n_reference_cycles, settings)
    if few_why:
        ctx.log(few_why)
    scale = 1.0 if settings.threshold_samples is None else \
        min(1.0, rec.n_samples / settings.threshold_samples)  # count thresholds per cycle length
    segments = parse_segments(settings.segments, rec.n_samples)
    model.t2_spe.set_alpha(settings.alpha)
    mpca = model.mpca
    mpca.set_limits(settings.mpca_explained_variance, settings.mpca_alpha_t2,
                    settings.mpca_alpha_spe)

    scanned = scan(model, rec, sample_contributions=settings.judge != "mpca")
    k = model.projection.n_components_
    prefix = [f"pc{c + 1}." if k > 1 else "" for c in range(k)]
    rule_thr = {f"{prefix[c]}rule{r}": float(t) * scale
                for r, t in rules.alarm_thresholds().items() for c in range(k)}
    n = model.chart.n

    def named(flags: dict[int, np.ndarray]) -> dict[str, np.ndarray]:
        return {f"{prefix[c]}rule{r}": f[:, c] for r, f in flags.items() for c in range(k)}

    def xbar_alarmed(flags: dict[int, np.ndarray]) -> bool:
        return bool(segment_alarms(named(flags), rule_thr, segments, n - 1, rec.n_samples,
                                   settings.scale_thresholds))

    mon = monitor(model, scanned.y, rules, settings.center_ewma, xbar_alarmed)
    t2, spe = scanned.t2, scanned.spe
    batch_t2, batch_spe = scanned.batch_t2, scanned.batch_spe
    batch_contributions = scanned.batch_contributions
    # scan with charts: every chart's series is there
    assert t2 is not None and spe is not None and batch_t2 is not None
    assert batch_spe is not None and batch_contributions is not None
    t2_beyond: np.ndarray = t2 > model.t2_spe.t2_limit_
    spe_beyond: np.ndarray = spe > model.t2_spe.spe_limit_
    rule_flags = named(mon.flags)
    xbar_alarms = segment_alarms(rule_flags, rule_thr, segments, n - 1, rec.n_samples,
                                 settings.scale_thresholds)
    t2_alarms = segment_alarms(
        {"t2": t2_beyond, "spe": spe_beyond},
        {"t2": settings.t2_threshold * scale, "spe": settings.spe_threshold * scale},
        segments, 0, rec.n_samples, settings.scale_thresholds,
    )
    batch_t2_beyond, batch_spe_beyond = batch_t2 > mpca.t2_limit_, batch_spe > mpca.spe_limit_
    mpca_alarms = batch_alarms(batch_t2, batch_spe, mpca.t2_limit_, mpca.spe_limit_,
                               rec.n_samples, settings.mpca_consecutive,
                               settings.mpca_immediate_factor)
    sums = cusum(mpca.spe_scores(batch_spe), settings.mpca_cusum_k, settings.mpca_cusum_cap)
    if settings.mpca_cusum_h is not None:
        mpca_alarms += cusum_alarms(sums, settings.mpca_cusum_h, rec.n_samples)
    judged = {"xbar_r": (xbar_alarms, t2_alarms + mpca_alarms),
              "t2_spe": (t2_alarms, xbar_alarms + mpca_alarms),
              "mpca": (mpca_alarms, xbar_alarms + t2_alarms),
              "any": (xbar_alarms + t2_alarms + mpca_alarms, [])}
    judged["loo_rms"] = ([], xbar_alarms + t2_alarms + mpca_alarms)
    shown = settings
    if loo is not None:
        judged["loo_rms"] = (loo_alarms(loo, rec.n_samples), judged["loo_rms"][1])
        shown = replace(settings, judge="loo_rms")
    alarms, other_alarms = judged[shown.judge]
    other_alarms = other_alarms + [a for a in alarms if differs[a["cycle"]]]
    alarms = sorted((a for a in alarms if not differs[a["cycle"]]),
                    key=lambda a: (a["cycle"], a["sample"]))
    for alarm in alarms + other_alarms:
        alarm["time_s"] = round(alarm["sample"] * rec.sample_time, 4)
    contributions = scanned.contributions
    by_batch = np.zeros(rec.n_cycles, dtype=bool)
    by_batch[[a["cycle"] for a in mpca_alarms]] = True
    if settings.judge == "any":  # cycles only the batch chart alarmed: its contributions
        by_batch &= ~(t2_beyond.sum(axis=1) > settings.t2_threshold)
        by_batch &= ~(spe_beyond.sum(axis=1) > settings.spe_threshold)
    if loo is not None:
        contributions = loo_contributions(loo, list(model.preprocess.channel_joints_),
                                          list(model.preprocess.channel_names_))
    elif settings.judge == "mpca":
        contributions = batch_contributions
    elif settings.judge == "any":
        assert contributions is not None  # computed for every judge but mpca
        contributions = np.where(by_batch[:, None], batch_contributions, contributions)
    assert contributions is not None  # the per-sample ones whenever the judge reads them
    batch = {"t2": batch_t2, "spe": batch_spe, "t2_beyond": batch_t2_beyond,
             "spe_beyond": batch_spe_beyond, "contributions": batch_contributions,
             "cusum": sums}

    result = report.build(
        rec=rec, model=model, mon=mon, rules=rules, rule_flags=rule_flags, t2=t2, spe=spe,
        t2_beyond=t2_beyond, spe_beyond=spe_beyond, alarms=alarms,
        other_alarms=other_alarms,
        contributions=contributions, settings=shown, segments=segments, batch=batch,
    )
    add_comparison(result, rec, comparison, few_why, loo)
    result["tags"] = {"judge": shown.judge}  # which chart decided, on the run
    return result
