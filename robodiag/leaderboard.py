"""The leaderboard of `+stage=compare`: which configuration of the compared runs is best.

A row is a tracked stage run. Its columns are the run, its stage, its status and the chosen
metric (or the metrics most of the runs share) first, then what differs between the compared
runs (the config choices and the settings the stage read, from the run's tags and params: only
keys whose values differ), as many as fit the width; the others are named under the table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from robodiag.errors import ConfigError

WIDTH = 100
#: Keys that differ between runs for reasons other than what was computed.
NOISE = ("seconds", "tracking.", "hydra.", "quiet", "force", "fail_on_fault", "run_dir")


@dataclass
class RunRow:
    """One run: its id, name, status, what it was configured with, its metrics and stage."""

    run_id: str
    name: str
    status: str
    config: dict[str, str]
    metrics: dict[str, float]
    stage: str = ""


def from_mlflow(run: Any) -> RunRow:
    """A RunRow from an MLflow run: config = its ``choice.*`` tags and its params."""
    config = {k.removeprefix("choice."): v for k, v in run.data.tags.items()
              if k.startswith("choice.")}
    config.update(run.data.params)
    return RunRow(run.info.run_id, run.info.run_name or "", run.info.status, config,
                  dict(run.data.metrics), run.data.tags.get("stage", ""))


def parse_where(where: Any) -> dict[str, str]:
    """``key:value`` (or a list of them) -> {key: value}; ConfigError for anything else.

    ``compare.where=<group>:<option>`` or ``compare.where=[<group>:<option>,<key>:<value>]``
    (``key=value`` works too when quoted for Hydra).
    """
    if where is None or where == "":
        return {}
    items = [where] if isinstance(where, str) else list(where)
    pairs = {}
    for part in items:
        text = str(part).strip()
        cut = min((i for i in (text.find(":"), text.find("=")) if i > 0), default=-1)
        key, value = (text[:cut].strip(), text[cut + 1:].strip()) if cut > 0 else ("", "")
        if not key or not value:
            raise ConfigError(f"compare.where={where!r}: use key:value or a list of them, e.g. "
                              "compare.where=bounds:dynamic or compare.where=[fault:none]")
        pairs[key] = value
    return pairs


def matches(row: RunRow, where: Mapping[str, str]) -> bool:
    """Whether a run's config (choices and params) has every `where` value."""
    return all(row.config.get(key, "").strip('"') == value for key, value in where.items())


def differing_keys(rows: Sequence[RunRow]) -> list[str]:
    """Config keys whose values differ between `rows` (choices first, then settings)."""
    keys = sorted({k for r in rows for k in r.config if not k.startswith(NOISE)})
    differ = [k for k in keys if len({r.config.get(k) for r in rows}) > 1]
    choices = [k for k in differ if "." not in k]
    return choices + [k for k in differ if "." in k and not any(
        k.startswith(f"{c}.") for c in choices)]


def check_metric(rows: Sequence[RunRow], metric: str | None) -> None:
    """ConfigError listing the available metrics when `metric` is none of the runs'."""
    if metric is None or not rows:
        return
    available = sorted({m for r in rows for m in r.metrics})
    if metric not in available:
        raise ConfigError(f"compare.metric '{metric}' is not logged by the compared runs; "
                          f"available: {', '.join(available) or 'none'}")


def ranked(rows: Sequence[RunRow], metric: str | None, order: str = "max") -> list[RunRow]:
    """Best first on `metric` (`order` max: higher is better, min: lower), runs without it
    last; else as given."""
    if metric is None:
        return list(rows)
    sign = -1.0 if order == "max" else 1.0

    def key(r: RunRow) -> float:
        value = r.metrics.get(metric)
        return sign * value if value is not None and math.isfinite(value) else math.inf

    return sorted(rows, key=key)


def _short(key: str) -> str:
    parts = key.split(".")
    return ".".join(parts[-2:]) if len(parts) > 2 else key


def shown_metrics(rows: Sequence[RunRow], metric: str | None, most: int = 2) -> list[str]:
    """`metric` alone when given; else the `most` metrics logged by the most runs."""
    if metric:
        return [metric]
    counts: dict[str, int] = {}
    for r in rows:
        for m in r.metrics:
            if not m.startswith(NOISE):
                counts[m] = counts.get(m, 0) + 1
    return sorted(counts, key=lambda m: (-counts[m], m))[:most]


def table(rows: Sequence[RunRow], metric: str | None
          ) -> tuple[list[str], list[list[str]], list[str]]:
    """(header, cells, differing keys) of the leaderboard: run, stage, status and the metrics
    first, then the differing keys (`render` keeps those that fit)."""
    keys = differing_keys(rows)
    metrics = shown_metrics(rows, metric)
    header = ["run", "stage", "status", *metrics, *(_short(k) for k in keys)]
    cells = []
    for r in rows:
        values = [r.metrics.get(m) for m in metrics]
        cells.append([r.run_id[:8], r.stage or "-", r.status.lower(),
                      *("-" if v is None else f"{v:.4g}" for v in values),
                      *(r.config.get(k, "-").strip('"') for k in keys)])
    return header, cells, keys


def render(header: list[str], cells: list[list[str]], width: int = WIDTH, fixed: int = 0
           ) -> tuple[list[str], list[int]]:
    """Aligned lines and the indices of the columns kept: the first `fixed` columns always,
    then each further one that still fits `width`."""
    widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(header)]
    keep: list[int] = []
    used = 0
    for i, w in enumerate(widths):
        if used + w + (2 if keep else 0) > width and i >= fixed:
            continue
        keep.append(i)
        used += w + (2 if len(keep) > 1 else 0)
    lines = ["  ".join(header[i].ljust(widths[i]) for i in keep).rstrip()]
    lines += ["  ".join(c[i].ljust(widths[i]) for i in keep).rstrip() for c in cells]
    return lines, keep


def hidden_note(hidden: Sequence[str], width: int = WIDTH, max_lines: int = 3) -> list[str]:
    """The differing keys left out of the table, in at most `max_lines` lines of `width`."""
    import textwrap

    if not hidden:
        return []
    head = f"(also differ: {len(hidden)} more keys, all in leaderboard.json: "

    def wrapped(n: int) -> list[str]:
        rest = len(hidden) - n
        text = head + ", ".join(hidden[:n]) + (f", ... {rest} more)" if rest else ")")
        return textwrap.wrap(text, width, subsequent_indent="    ")

    n = len(hidden)
    while n > 0 and len(wrapped(n)) > max_lines:
        n -= 1
    return wrapped(n)


def metric_figure(rows: Sequence[RunRow], metric: str, labels: Sequence[str]) -> Any:
    """A bar chart of `metric` per run (a matplotlib Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    values = [r.metrics.get(metric, float("nan")) for r in rows]
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(rows) + 1.2))
    ax.barh(range(len(rows)), values, color="tab:blue")
    ax.set_yticks(range(len(rows)), labels)
    ax.invert_yaxis()
    ax.set_xlabel(metric)
    ax.set_title(f"{metric} per run (best first)")
    fig.tight_layout()
    return fig
