"""The `fpde` config node (conf/fpde/default.yaml): engine settings checked against their keys."""

from __future__ import annotations

from typing import Any

from robodiag import registry
from robodiag.errors import ConfigError
from robodiag_fpde.engine import EE_SOURCES
from robodiag_fpde.variables import check_axes

DEFAULTS: dict[str, Any] = {
    "axes": ["x", "y"],
    "ee_source": "auto",
    "gripper_windows": [],
    "sensor_check": {"name": "plausibility"},
    "reasoner": {"name": "component_based"},
    "isolation": "dynamic",
    "residual_window": 25,
    "residual_margin": 2.0,
    "report_cycle": 0,
    "plots": True,
}


def fpde_settings(cfg: Any) -> dict[str, Any]:
    """Plain `fpde` settings with defaults filled in; ConfigError on an unknown key or bad value."""
    from omegaconf import DictConfig, OmegaConf

    node = cfg.get("fpde") if cfg is not None else None
    if isinstance(node, DictConfig):
        raw = OmegaConf.to_container(node, resolve=True)
    else:
        raw = dict(node or {})
    unknown = sorted(set(raw) - set(DEFAULTS))
    if unknown:
        raise ConfigError(
            f"unknown key(s) fpde.{', fpde.'.join(unknown)}; allowed: {', '.join(DEFAULTS)}"
        )
    out = {**DEFAULTS, **raw}
    out["axes"] = list(check_axes(out["axes"]))
    if out["ee_source"] not in EE_SOURCES:
        raise ConfigError(
            f"fpde.ee_source: '{out['ee_source']}' is not one of {', '.join(EE_SOURCES)}"
        )
    if not isinstance(out["gripper_windows"], list):
        raise ConfigError("fpde.gripper_windows must be a list of [start_s, end_s] pairs")
    if out["isolation"] not in ("dynamic", "kinematic"):
        raise ConfigError(
            f"fpde.isolation: '{out['isolation']}' is not one of dynamic, kinematic"
        )
    if not isinstance(out["residual_window"], int) or out["residual_window"] < 1:
        raise ConfigError(
            f"fpde.residual_window must be an int >= 1, got {out['residual_window']!r}"
        )
    if not isinstance(out["residual_margin"], (int, float)) or out["residual_margin"] <= 0:
        raise ConfigError(f"fpde.residual_margin must be > 0, got {out['residual_margin']!r}")
    if not isinstance(out["report_cycle"], int) or out["report_cycle"] < 0:
        raise ConfigError(f"fpde.report_cycle must be an int >= 0, got {out['report_cycle']!r}")
    return out


def build(kind: str, node: Any, where: str) -> Any:
    """Component of `kind` from a `{name: ..., params}` node; ConfigError when missing."""
    if node is None:
        raise ConfigError(
            f"config '{where}' is missing; choose one of: {', '.join(registry.names(kind))}"
        )
    return registry.create_from_config(kind, node, where)
