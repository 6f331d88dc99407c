"""Control-chart figures like paper 001 Figs. 11-12, with violations marked (matplotlib Figure)."""

from __future__ import annotations

from typing import Any

import numpy as np

CONDITION_COLOURS = ("tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:cyan")


def _colour_map(conditions: list[str]) -> dict[str, str]:
    uniq = list(dict.fromkeys(conditions))
    return {c: CONDITION_COLOURS[i % len(CONDITION_COLOURS)] for i, c in enumerate(uniq)}


def chart_figure(
    time: np.ndarray,
    series: np.ndarray,
    center: np.ndarray | None,
    upper: np.ndarray,
    lower: np.ndarray | None,
    marks: dict[str, np.ndarray],
    cycles: list[int],
    conditions: list[str],
    title: str,
    ylabel: str,
    log: bool = False,
) -> Any:
    """One chart: series of the chosen cycles, limits (upper red, lower blue), marked points.

    `series` (cycles, points); `marks` label -> bool (cycles, points) of points to mark.
    """
    from matplotlib.figure import Figure  # no pyplot: no global figure state, Agg canvas

    fig = Figure(figsize=(11, 4.2))
    ax = fig.subplots()
    colours = _colour_map([conditions[c] for c in cycles])
    seen: set[str] = set()
    for c in cycles:
        label = conditions[c] if conditions[c] not in seen else None
        seen.add(conditions[c])
        ax.plot(time, series[c], lw=0.6, color=colours[conditions[c]], label=label, alpha=0.8)
    marker_styles = (("x", "red"), (".", "darkorange"), ("^", "magenta"), ("s", "black"))
    for (name, mask), (marker, colour) in zip(marks.items(), marker_styles, strict=False):
        pts = [(time[mask[c]], series[c][mask[c]]) for c in cycles]
        xs = np.concatenate([p[0] for p in pts]) if pts else np.empty(0)
        ys = np.concatenate([p[1] for p in pts]) if pts else np.empty(0)
        if xs.size:
            ax.scatter(xs, ys, s=9, marker=marker, color=colour, label=f"{name} ({xs.size})",
                       zorder=3, linewidths=0.7)
    ax.plot(time, np.broadcast_to(upper, time.shape), color="red", lw=1.0, label="UCL")
    if lower is not None:
        ax.plot(time, np.broadcast_to(lower, time.shape), color="blue", lw=1.0, label="LCL")
    if center is not None:
        ax.plot(time, center, color="black", lw=0.6, ls="--", label="CL")
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("time in cycle (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=7, ncol=3)
    fig.tight_layout()
    return fig


def pick_cycles(conditions: list[str], limit: int) -> list[int]:
    """Up to `limit` cycles, spread over the conditions present (first cycles of each)."""
    by_condition: dict[str, list[int]] = {}
    for i, c in enumerate(conditions):
        by_condition.setdefault(c, []).append(i)
    picked: list[int] = []
    depth = 0
    while len(picked) < min(limit, len(conditions)):
        for members in by_condition.values():
            if depth < len(members) and len(picked) < limit:
                picked.append(members[depth])
        depth += 1
    return sorted(picked)


def batch_figure(
    t2: np.ndarray,
    spe: np.ndarray,
    limits: tuple[float, float],
    immediate_factor: float | None,
    alarmed: np.ndarray,
    cusum: np.ndarray,
    cusum_h: float | None,
    conditions: list[str],
) -> Any:
    """The batch-level chart: T² and SPE of every cycle (log scale), limits, alarmed cycles,
    and the CUSUM of the batch SPE with its decision interval."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 7.6))
    axes = fig.subplots(3, 1, sharex=True)
    cycles = np.arange(t2.size)
    colours = _colour_map(conditions)
    for ax, values, limit, name in zip(axes[:2], (t2, spe), limits, ("T²", "SPE"), strict=True):
        values = np.maximum(values, 1e-12)
        for cond, colour in colours.items():
            mine = np.array([c == cond for c in conditions], dtype=bool)
            ax.plot(cycles[mine], values[mine], "o", ms=3.5, color=colour, label=cond)
        ax.plot(cycles, values, lw=0.4, color="grey", zorder=0)
        beyond = values > limit
        ax.scatter(cycles[beyond & ~alarmed], values[beyond & ~alarmed], s=40,
                   facecolors="none", edgecolors="darkorange", label="beyond, not alarmed")
        ax.scatter(cycles[alarmed & beyond], values[alarmed & beyond], s=40, marker="x",
                   color="red", label=f"beyond, alarmed ({int((alarmed & beyond).sum())})",
                   zorder=3)
        ax.axhline(limit, color="red", lw=1.0, label=f"limit {limit:.4g}")
        if immediate_factor is not None:
            ax.axhline(immediate_factor * limit, color="red", lw=0.8, ls="--",
                       label=f"{immediate_factor:g}x limit (alarms at once)")
        ax.set_yscale("log")
        ax.set_ylabel(f"batch {name}")
        ax.legend(loc="upper left", fontsize=7, ncol=3)
    ax = axes[2]
    ax.plot(cycles, cusum, "o-", ms=3, lw=0.8, color="tab:blue", label="CUSUM of batch SPE")
    if cusum_h is not None:
        over = cusum > cusum_h
        ax.axhline(cusum_h, color="red", lw=1.0, label=f"decision interval h = {cusum_h:g}")
        ax.scatter(cycles[over], cusum[over], s=40, marker="x", color="red",
                   label=f"beyond h ({int(over.sum())} cycles)", zorder=3)
    ax.set_ylabel("CUSUM")
    ax.legend(loc="upper left", fontsize=7, ncol=3)
    from matplotlib.ticker import MaxNLocator

    axes[0].set_title(f"Batch-level MPCA chart: one point per cycle, {int(alarmed.sum())} "
                      "cycles alarmed")
    axes[2].set_xlabel("cycle")
    axes[2].xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.tight_layout()
    return fig
