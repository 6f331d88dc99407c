"""Built-in stages of the core: the plugin listing and the leaderboard of tracked runs."""

from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.registry import broken, config_group, describe, groups, kinds, stage

WIDTH = 100


@dataclass
class PluginsSettings:
    """``plugins``: how `+stage=plugins` lists the plugins."""

    verbose: bool = False  # every entry's full description and its parameters


def _origin(origin: str) -> str:
    """``spc`` for a plugin of the robodiag distribution, ``plugin, distribution`` otherwise."""
    plugin, _, package = origin.partition(", ")
    return plugin if package in ("", "robodiag") else origin


def _clip(text: str, width: int) -> str:
    return text if len(text) <= width else text[:max(width - 3, 0)].rstrip() + "..."


def _entry_lines(name: str, params: str, doc: str, origin: str, verbose: bool,
                 name_width: int) -> list[str]:
    """One line per entry (`verbose`: its whole description and parameters, wrapped)."""
    tag = f"[{_origin(origin)}]"
    lead = f"  {name:<{name_width}}  "
    if not verbose:
        room = WIDTH - len(lead) - len(tag) - 2
        if room < 20:  # a long name: the description on the next line
            return [_clip(f"  {name}  {tag}", WIDTH), "      " + _clip(doc, WIDTH - 6)]
        return [f"{lead}{_clip(doc, room):<{room}}  {tag}".rstrip()]
    indent = " " * 6
    lines = [_clip(f"  {name}  {tag}", WIDTH)]
    lines += textwrap.wrap(doc, WIDTH, initial_indent=indent, subsequent_indent=indent)
    if params:
        lines += textwrap.wrap(params, WIDTH, initial_indent=indent + "- ",
                               subsequent_indent=indent + "  ")
    return lines


@stage("core.plugins", config=("plugins",), cache=False)
def list_plugins(inputs: dict, cfg: DictConfig, ctx: StageContext) -> dict[str, Any]:
    """Every declared kind and registered plugin entry, with its package (and parameters)."""
    verbose = bool(cfg.get("plugins", {}).get("verbose", False))
    listing = describe()
    declared = kinds()
    name_width = min(28, max((len(e[0]) for v in listing.values() for e in v), default=8))
    lines = []
    for name, definition in declared.items():
        entries = listing.get(name, [])
        lines += textwrap.wrap(f"{name} ({definition.description}; kind of {definition.plugin})"
                               f": {len(entries)}", WIDTH, subsequent_indent="    ")
        for entry in entries:
            lines += _entry_lines(*entry, verbose=verbose, name_width=name_width)
    config_groups = groups()
    if config_groups:
        lines += textwrap.wrap("config groups: " + ", ".join(
            f"{g} [{d.plugin}]" for g, d in sorted(config_groups.items())), WIDTH,
            subsequent_indent="    ")
    failed = broken()
    for plugin, reason in sorted(failed.items()):
        lines += textwrap.wrap(f"BROKEN plugin {plugin}: {reason}", WIDTH,
                               subsequent_indent="    ")
    if not verbose:
        lines.append("(plugins.verbose=true: every description and parameter)")
    counts = {name: len(listing.get(name, [])) for name in declared}
    return {"text": "\n".join(_clip(line, WIDTH) for line in lines),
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
    first = len(header) - len(keys)  # run, stage, status and the metrics: always shown
    lines, kept = lb.render(header, cells, fixed=first)
    hidden = [k for i, k in enumerate(keys) if first + i not in kept]
    lines += lb.hidden_note(hidden)
    if not keys:
        lines.append("(the compared runs have the same configuration)")
    table = [{"run_id": r.run_id, "name": r.name, "status": r.status,
              "config": {k: r.config.get(k) for k in keys}, "metrics": r.metrics} for r in rows]
    files: dict[str, Any] = {"leaderboard.json": table}
    if metric:
        labels = [" ".join(c[first:first + 3]) or c[0] for c in cells]
        files[f"compare_{metric}.png"] = lb.metric_figure(rows, metric, labels)
    return {"text": "\n".join(lines), "files": files,
            "summary": {"leaderboard_runs": len(rows), "differing_keys": keys}}


config_group("plugins", schema=PluginsSettings)
