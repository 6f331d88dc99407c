"""Figures like the paper's Figs 4-6: measured trajectories, bounds, characteristic values."""

from __future__ import annotations

from typing import Any

import numpy as np


def _mark(ax: Any, t: np.ndarray, y: np.ndarray, ci: np.ndarray, marker: str, label: str) -> None:
    hits = ci[ci >= 0]
    if hits.size:
        ax.plot(t[hits], y[hits], marker, color="crimson", ms=7, mfc="none", label=label)


def _panel(ax: Any, det: dict[str, Any], cycle: int, var: int, marks: list[tuple[int, str, str]],
           ylabel: str) -> None:
    t = np.asarray(det["t"])
    values = np.asarray(det["values"])[cycle, :, var]
    ax.plot(t, values, "-", color="tab:blue", lw=1.2, label="tested")
    ax.plot(t, np.asarray(det["lower"])[:, var], "--", color="0.4", lw=0.8, label="bounds")
    ax.plot(t, np.asarray(det["upper"])[:, var], "--", color="0.4", lw=0.8)
    for source, marker, label in marks:
        _mark(ax, t, values, np.asarray(det["ci"])[cycle, :, source], marker, label)
    edges = np.asarray(det["edges"]) * float(det["sample_time"])
    for j in np.flatnonzero(np.asarray(det["suppressed"])):
        ax.axvspan(edges[j], edges[j + 1], color="gold", alpha=0.25, lw=0)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)


def end_effector_figure(det: dict[str, Any], cycle: int = 0) -> Any:
    """Fig. 4: end-effector position and speed per axis, bounds and characteristic values."""
    from matplotlib.figure import Figure

    axes = list(det["axes"])
    a = len(axes)
    fig = Figure(figsize=(9, 2.2 * 2 * a), layout="constrained")
    plots = fig.subplots(2 * a, 1, sharex=True)
    for e in range(2 * a):
        name = axes[e % a] + ("v" if e >= a else "")
        unit = "m/s" if e >= a else "m"
        _panel(plots[e], det, cycle, e, [(e, "*" if e % a == 0 else "o",
                                          f"characteristic value {name}")], f"{name} ({unit})")
    plots[0].legend(loc="best", fontsize=7)
    plots[-1].set_xlabel("time (s)")
    fig.suptitle(f"FPDE fault analysis of the end-effector (cycle {cycle})")
    return fig


def joint_figure(det: dict[str, Any], cycle: int = 0, velocity: bool = False) -> Any:
    """Fig. 5 (positions) or Fig. 6 (speeds): joints with the end-effector's characteristic
    instants marked ('*' from x, 'o' from y)."""
    from matplotlib.figure import Figure

    axes = list(det["axes"])
    a = len(axes)
    n = (len(det["variables"]) - 2 * a) // 2
    fig = Figure(figsize=(9, 2.2 * n), layout="constrained")
    plots = np.atleast_1d(fig.subplots(n, 1, sharex=True))
    markers = ["*", "o", "^"]
    for i in range(n):
        var = 2 * a + (n if velocity else 0) + i
        off = a if velocity else 0
        src = [(e + off, markers[e], f"characteristic value of {axes[e].upper()}")
               for e in range(a)]
        unit = "rad/s" if velocity else "rad"
        _panel(plots[i], det, cycle, var, src, f"joint {i + 1} ({unit})")
    plots[0].legend(loc="best", fontsize=7)
    plots[-1].set_xlabel("time (s)")
    fig.suptitle(f"FPDE fault analysis of the joint {'speeds' if velocity else 'trajectories'}")
    return fig
