"""Fault reaction of FPDE: a configured action per fault class."""

from __future__ import annotations

from robodiag.errors import ConfigError
from robodiag.registry import component

#: Actions from the least to the most drastic.
ACTIONS = ("none", "log_only", "reduced_speed", "reconfiguration_request", "emergency_stop")
CLASSES = {"J": "joint", "L": "link", "S": "sensor", "M": "modelling"}


def fault_class(name: str) -> str:
    """Class of a reported component: ``J2`` joint, ``S:q_fb_1`` sensor, ``Mxv`` modelling."""
    return CLASSES.get(name[:1], "modelling")


@component("reaction", "policy")
class ReactionPolicy:
    """Action per fault class (emergency_stop, reduced_speed, reconfiguration_request, log_only)."""

    def __init__(
        self,
        joint: str = "emergency_stop",
        link: str = "reconfiguration_request",
        sensor: str = "reduced_speed",
        modelling: str = "log_only",
    ) -> None:
        self.joint = joint
        self.link = link
        self.sensor = sensor
        self.modelling = modelling

    def fit(self) -> ReactionPolicy:
        """Validate the configured actions."""
        for cls in CLASSES.values():
            action = getattr(self, cls)
            if action not in ACTIONS[1:]:
                raise ConfigError(
                    f"reaction.{cls}: unknown action '{action}'; choose one of "
                    f"{', '.join(ACTIONS[1:])}"
                )
        self.actions_ = {cls: getattr(self, cls) for cls in CLASSES.values()}
        return self

    def decide(self, faults: list[list[str]]) -> dict:
        """The action for one cycle's per-interval fault lists: the most drastic one that applies.

        Returns ``{"action", "interval" (1-based, first interval that triggers it, or None),
        "cause" (components of that interval in the triggering class), "by_class"}``.
        """
        by_class: dict[str, str] = {}
        best, at, cause = "none", None, []
        for j, names in enumerate(faults, start=1):
            for name in names:
                cls = fault_class(name)
                action = self.actions_[cls]
                by_class[cls] = action
                if ACTIONS.index(action) > ACTIONS.index(best):
                    best, at = action, j
                    cause = [m for m in names if self.actions_[fault_class(m)] == action]
        return {"action": best, "interval": at, "cause": cause, "by_class": by_class}
