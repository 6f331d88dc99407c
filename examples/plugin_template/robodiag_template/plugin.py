"""Entry-point module: the template plugin's kind, config groups, components and stage."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from robodiag.registry import config_group, kind
from robodiag.testing import contract


class Smoother(Protocol):
    """Smooths a series along its last axis (a new kind, declared by this plugin)."""

    def smooth(self, x: Any) -> Any:
        """`x` (..., n) smoothed along its last axis, same shape."""


@dataclass
class DriftSettings:
    """``drift`` group: when a joint's tracking error has drifted from the reference."""

    joints: list[int] | None = None  # 1-based; null: every joint with q_cmd/q_fb channels
    threshold: float = 6.0  # alarm when the drift exceeds this many reference sigmas


kind("smoother", "smooths a series along its last axis", Smoother)


@contract("smoother")
def check_smoother(smoother: Any) -> None:
    """The kind's contract (robodiag.testing.check_contract runs it on every smoother): the
    same shape back, a constant series unchanged, and no wider range than the input's."""
    x = np.random.default_rng(0).normal(size=(3, 200))
    y = np.asarray(smoother.smooth(x))
    assert y.shape == x.shape, f"{type(smoother).__name__}: shape {y.shape}, not {x.shape}"
    np.testing.assert_allclose(smoother.smooth(np.full((2, 50), 4.0)), 4.0, atol=1e-12)
    assert y.min() >= x.min() - 1e-12 and y.max() <= x.max() + 1e-12


config_group("smoother", kind="smoother", default="moving_average")
config_group("drift", schema=DriftSettings)

from robodiag_template import components, stages  # noqa: E402, F401  (registrations)
