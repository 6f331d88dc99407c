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
    from robodiag.leaderboard import parse_where

    parse_where(node.get("where"))
    if node.get("order", "max") not in ("max", "min"):
        raise ConfigError(f"compare.order={node.get('order')!r}: use max (a higher metric is "
                          "better) or min (lower is better)")
    if cfg.tracking.backend == "none":
        raise ConfigError("+stage=compare reads the tracking store: use tracking=sqlite or server")


@stage("core.compare", config=("tracking", "compare"), cache=False, check=_check_compare)
def compare(inputs: dict, cfg: DictConfig, ctx: StageContext) -> dict[str, Any]:
    """Leaderboard of tracked stage runs: what differs between them, best first on a metric."""
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    from robodiag import leaderboard as lb
    from robodiag.tracking import _retry, prepare_store

    uri, exp_id = prepare_store(cfg.tracking)
    client = MlflowClient(tracking_uri=uri)
    filters = ["tags.`robodiag.kind` = 'stage'", "tags.`robodiag.computed` = 'true'",
               "tags.plugin != 'core.compare'", "tags.plugin != 'core.plugins'"]
    for key in ("robot", "stage", "pipeline"):
        value = cfg.compare.get(key)
        if value:
            filters.append(f"tags.{key} = '{value}'")
    where = lb.parse_where(cfg.compare.get("where"))
    limit = int(cfg.compare.max_runs)
    try:
        runs = _retry(client.search_runs, [exp_id], " and ".join(filters),
                      max_results=min(MAX_COMPARE_RUNS, max(1000, limit)),
                      order_by=["attributes.start_time DESC"])
    except MlflowException as exc:
        raise ConfigError(f"+stage=compare: the store refused the query ({exc.message})"
                          ) from None
    rows = [r for r in map(lb.from_mlflow, runs) if lb.matches(r, where)][:limit]
    metric = cfg.compare.get("metric")
    lb.check_metric(rows, metric)
    rows = lb.ranked(rows, metric, str(cfg.compare.get("order", "max")))
    if not rows:
        return {"text": "no tracked runs match (compare.robot / compare.stage / compare.where)",
                "summary": {"leaderboard_runs": 0}}
    header, cells, keys = lb.table(rows, metric)
    lines = lb.render(header, cells)
    shown = lines[0].split()
    hidden = [k for k in keys if lb._short(k) not in shown]
    if hidden:
        lines.append(f"(also differ, in leaderboard.json: {', '.join(hidden)})")
    if not keys:
        lines.append("(the compared runs have the same configuration)")
    table = [{"run_id": r.run_id, "name": r.name, "status": r.status,
              "config": {k: r.config.get(k) for k in keys}, "metrics": r.metrics} for r in rows]
    files: dict[str, Any] = {"leaderboard.json": table}
    if metric:
        labels = [" ".join(c[1:1 + len(keys)]) or c[0] for c in cells]
        files[f"compare_{metric}.png"] = lb.metric_figure(rows, metric, labels)
    return {"text": "\n".join(lines), "files": files,
            "summary": {"leaderboard_runs": len(rows), "differing_keys": keys}}
