"""Figures of the health evaluation: RHI surface (paper 001 Fig. 14), membership functions (Fig. 7).

Figures are built with ``matplotlib.figure.Figure`` (no pyplot state, no GUI backend); the runner
saves them as PNG.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag_health.mamdani import RhiMamdani


def rhi_surface(
    fuzzy: RhiMamdani, points: int, marker: tuple[float, float, float] | None = None
) -> Any:
    """3-D surface of RHI over the RAEI x RTI universes, with the evaluated robot marked."""
    from matplotlib.figure import Figure

    (a0, a1), (t0, t1) = fuzzy.input_universes_["raei"], fuzzy.input_universes_["rti"]
    raei, rti = np.meshgrid(np.linspace(a0, a1, points), np.linspace(t0, t1, points))
    rhi = np.asarray(fuzzy.evaluate(raei, rti))  # an array for the grid's arrays
    fig = Figure(figsize=(6.4, 5.0))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(raei, rti, rhi, cmap="viridis", linewidth=0, antialiased=True, alpha=0.8)
    if marker is not None:
        a, t, r = marker
        ax.plot([a, a], [t, t], [0.0, r], color="red", linewidth=1.5)
        ax.scatter([a], [t], [r], color="red", s=40, depthshade=False,
                   label=f"this robot: RHI {r:.3f}")
        ax.legend(loc="upper left")
    ax.set_xlabel("RAEI")
    ax.set_ylabel("RTI")
    ax.set_zlabel("RHI")
    ax.set_zlim(0.0, 1.0)
    ax.set_title(f"RHI surface (max {rhi.max():.3f}, min {rhi.min():.3f})")
    return fig


def membership_functions(fuzzy: RhiMamdani) -> Any:
    """Membership functions of RAEI, RTI and RHI, one panel each."""
    from matplotlib.figure import Figure

    panels = [
        (name.upper(), fuzzy.input_universes_[name], fuzzy.input_sets_[name])
        for name in fuzzy.input_names
    ]
    out = fuzzy.output_universe_
    panels.append((fuzzy.output_name_.upper(), (out[0], out[-1]), fuzzy.output_sets_))
    fig = Figure(figsize=(6.4, 7.5), layout="constrained")
    for ax, (title, universe, sets) in zip(fig.subplots(len(panels), 1), panels, strict=True):
        x = np.linspace(*universe, 501)
        for mf in sets:
            ax.plot(x, mf(x), label=mf.label.replace("_", " "))
        ax.set_xlim(*universe)
        ax.set_ylim(0.0, 1.05)
        ax.set_ylabel("membership")
        ax.set_title(title)
        ax.legend(loc="center left", fontsize="small")
    return fig
