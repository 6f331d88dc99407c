"""Figures of the ml plugin: confusion matrices and permutation importance (matplotlib)."""

from __future__ import annotations

from typing import Any

import numpy as np


def _matrix(ax: Any, matrix: np.ndarray, classes: list[str], title: str) -> None:
    ax.imshow(matrix, cmap="Blues")
    ax.set_xticks(range(len(classes)), [f"pred {c}" for c in classes], rotation=20, fontsize=7)
    ax.set_yticks(range(len(classes)), classes, fontsize=7)
    for (r, c), v in np.ndenumerate(matrix):
        ax.text(c, r, str(int(v)), ha="center", va="center",
                color="white" if v > matrix.max() / 2 else "black")
    ax.set_title(title, fontsize=8)


def confusion_figure(overall: np.ndarray, classes: list[str], pairs: dict[str, Any]) -> Any:
    """Overall matrix and one 2x2 matrix per class pair, side by side."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.2 * (1 + len(pairs)), 3.2), layout="constrained")
    axes = fig.subplots(1, 1 + len(pairs), squeeze=False)[0]
    _matrix(axes[0], overall, classes, "all classes")
    for ax, (name, pair) in zip(axes[1:], pairs.items(), strict=True):
        _matrix(ax, np.asarray(pair["matrix"]), pair["classes"], name.replace("_vs_", " vs "))
    return fig


def importance_figure(names: list[str], mean: np.ndarray, std: np.ndarray) -> Any:
    """Permutation importance per feature (drop in accuracy), largest first."""
    from matplotlib.figure import Figure

    order = np.argsort(mean)
    fig = Figure(figsize=(6, 0.3 * len(names) + 1.2), layout="constrained")
    ax = fig.subplots()
    ax.barh(np.arange(len(names)), mean[order], xerr=std[order], color="tab:blue")
    ax.set_yticks(np.arange(len(names)), [names[k] for k in order], fontsize=7)
    ax.set_xlabel("accuracy drop when the feature is permuted")
    return fig
