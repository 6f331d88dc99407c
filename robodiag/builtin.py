"""Built-in stages of the core: the plugin listing and the leaderboard of tracked runs."""

from __future__ import annotations

import re
from typing import Any

from omegaconf import DictConfig

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.registry import broken, describe, groups, kinds, stage


@stage("core.plugins", cache=False)
def list_plugins(inputs: dict, cfg: DictConfig, ctx: StageContext) -> dict[str, Any]:
    """Every declared kind and registered plugin entry, with its parameters and its package."""
    listing = describe()
    declared = kinds()
    lines = []
    for name, definition in declared.items():
        entries = listing.get(name, [])
        lines.append(f"{name} ({definition.description}; kind of {definition.plugin}): "
                     f"{len(entries)}")
        for entry_name, params, doc, origin in entries:
            lines.append(f"  {entry_name:<28} {doc}  [{origin}]")
            if params:
                lines.append(f"  {'':<28}   {params}")
    config_groups = groups()
    if config_groups:
        lines.append("config groups: "
                     + ", ".join(f"{g} [{d.plugin}]" for g, d in sorted(config_groups.items())))
    failed = broken()
    for plugin, reason in sorted(failed.items()):
        lines.append(f"BROKEN plugin {plugin}: {reason}")
    counts = {name: len(listing.get(name, [])) for name in declared}
    return {"text": "\n".join(lines),
            "summary": {"plugins": counts, "broken_plugins": sorted(failed)}}


def _leaderboard_rows(runs: Any, metric: str | None) -> tuple[list[str], list[list[str]]]:
    metric_names = sorted({m for r in runs for m in r.data.metrics if m != "seconds"})
    if metric:
        metric_names = [metric] + [m for m in metric_names if m != metric]
    metric_names = metric_names[:6]
    header = ["run", "robot", "pipeline", "stage", "components", "status", *metric_names]
    rows = []
    for r in runs:
        tags = r.data.tags
        comps = ",".join(f"{k.split('.', 1)[1]}={v}" for k, v in sorted(tags.items())
                         if k.startswith("component."))
        values = [r.data.metrics.get(m) for m in metric_names]
        rows.append([
            r.info.run_id[:8], tags.get("robot", ""), tags.get("pipeline", ""),
            tags.get("stage", ""), comps, r.info.status,
            *("" if v is None else f"{v:.4g}" for v in values),
        ])
    return header, rows


#: The most runs one MLflow search returns.
MAX_COMPARE_RUNS = 50_000


def _check_compare(cfg: DictConfig) -> None:
    """compare reads the store; its values go into an MLflow query: plain names only."""
    node = cfg.compare
    for key in ("robot", "stage", "pipeline", "metric"):
        value = node.get(key)
        if value is not None and not re.fullmatch(r"[A-Za-z0-9_.\-]+", str(value)):
            raise ConfigError(f"compare.{key}={value!r}: use a plain name (letters, digits, "
                              "'_', '.', '-')")
    if not 1 <= int(node.max_runs) <= MAX_COMPARE_RUNS:
        raise ConfigError(f"compare.max_runs must be between 1 and {MAX_COMPARE_RUNS} (MLflow's "
                          f"search limit), got {node.max_runs}")
    if cfg.tracking.backend == "none":
        raise ConfigError("+stage=compare reads the tracking store: use tracking=sqlite or server")


@stage("core.compare", config=("tracking", "compare"), cache=False, check=_check_compare)
def compare(inputs: dict, cfg: DictConfig, ctx: StageContext) -> dict[str, Any]:
    """Leaderboard of tracked stage runs, filterable by robot, stage and pipeline."""
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    from robodiag.tracking import _retry, prepare_store

    uri, exp_id = prepare_store(cfg.tracking)
    client = MlflowClient(tracking_uri=uri)
    filters = ["tags.`robodiag.kind` = 'stage'", "tags.`robodiag.computed` = 'true'",
               "tags.plugin != 'core.compare'", "tags.plugin != 'core.plugins'"]
    for key in ("robot", "stage", "pipeline"):
        value = cfg.compare.get(key)
        if value:
            filters.append(f"tags.{key} = '{value}'")
    order = [f"metrics.{cfg.compare.metric} DESC"] if cfg.compare.metric else []
    try:
        runs = _retry(client.search_runs, [exp_id], " and ".join(filters),
                      max_results=int(cfg.compare.max_runs),
                      order_by=order + ["attributes.start_time DESC"])
    except MlflowException as exc:
        raise ConfigError(f"+stage=compare: the store refused the query ({exc.message}); "
                          "check compare.metric") from None
    header, rows = _leaderboard_rows(runs, cfg.compare.metric)
    columns = zip(header, *rows, strict=True)
    widths = [max(len(str(x)) for x in col) for col in columns] if rows else []
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))] if rows else []
    lines += ["  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)) for row in rows]
    text = "\n".join(lines) if rows else "no tracked runs match (compare.robot / compare.stage)"
    table = [dict(zip(header, row, strict=True)) for row in rows]
    return {"text": text, "files": {"leaderboard.json": table},
            "summary": {"leaderboard_runs": len(rows)}}
