"""The `fpde` config group: engine settings (`FpdeSettings`), checked against their keys."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from robodiag import registry
from robodiag.errors import ConfigError
from robodiag.settings import read_settings
from robodiag_fpde.engine import EE_SOURCES
from robodiag_fpde.variables import check_axes


@dataclass
class FpdeSettings:
    """FPDE engine settings, the ``fpde`` group (paper 000)."""

    axes: list[str] = field(default_factory=lambda: ["x", "y"])  # first-priority coordinates
    # auto: ee_* channels if recorded, else FK of the joint sensors; measured: require ee_*
    # channels; model: always FK (no link reasoning)
    ee_source: str = "auto"
    gripper_windows: list[Any] = field(default_factory=list)  # [[start_s, end_s], ...] not judged
    # sensor plausibility and reasoning components: {name: <registered>, <param>: ...}
    sensor_check: dict[str, Any] = field(default_factory=lambda: {"name": "plausibility"})
    reasoner: dict[str, Any] = field(default_factory=lambda: {"name": "component_based"})
    # dynamic: the joint behind an orientation fault is the one whose row of the closed-loop
    # model (controller + rigid dynamics) is violated; kinematic: the fewest out-of-bounds
    # joints that explain the end-effector
    isolation: str = "dynamic"
    residual_window: int = 25  # samples averaged in the dynamic residual
    residual_margin: float = 2.0  # threshold = margin x the largest residual of the healthy ref
    report_cycle: int = 0  # the cycle shown as Table 2 and in the figures
    plots: bool = True


def fpde_settings(cfg: Any) -> FpdeSettings:
    """The ``fpde`` node of `cfg` as FpdeSettings, checked (defaults for absent keys)."""
    node = cfg.get("fpde") if cfg is not None else None
    out = read_settings(node, FpdeSettings, "fpde")  # keys and types
    out.axes = list(check_axes(out.axes))
    if out.ee_source not in EE_SOURCES:
        raise ConfigError(
            f"fpde.ee_source: '{out.ee_source}' is not one of {', '.join(EE_SOURCES)}")
    if out.isolation not in ("dynamic", "kinematic"):
        raise ConfigError(f"fpde.isolation: '{out.isolation}' is not one of dynamic, kinematic")
    if out.residual_window < 1:
        raise ConfigError(f"fpde.residual_window must be an int >= 1, got {out.residual_window!r}")
    if out.residual_margin <= 0:
        raise ConfigError(f"fpde.residual_margin must be > 0, got {out.residual_margin!r}")
    if out.report_cycle < 0:
        raise ConfigError(f"fpde.report_cycle must be an int >= 0, got {out.report_cycle!r}")
    return out


def build(kind: str, node: Any, where: str) -> Any:
    """Component of `kind` from a `{name: ..., params}` node; ConfigError when missing."""
    if node is None:
        raise ConfigError(
            f"config '{where}' is missing; choose one of: {', '.join(registry.names(kind))}"
        )
    return registry.create_from_config(kind, node, where)
