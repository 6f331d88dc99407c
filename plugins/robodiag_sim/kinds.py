"""The kind the sim plugin declares: a fault model of the digital twin."""

from __future__ import annotations

from typing import Any, Protocol

from robodiag.registry import kind


class FaultModel(Protocol):
    """A physical or sensor fault of the twin, with a severity, an onset and a duration.

    ``check`` is called once per robot; the twin then asks each fault where it acts: in the
    physical parameters (``apply``), the servo setpoint, an external torque, or the recorded
    channels (``corrupt``). Each returns None where the fault does not act.
    """

    def check(self, robot: Any, where: str) -> None:
        """ConfigError if the fault does not fit `robot` (e.g. a joint it does not have)."""

    def active(self, t: Any) -> Any:
        """Boolean mask of the times t at which the fault acts."""

    def component(self) -> str:
        """Ground-truth component of the fault (J<i>, L<i>, S:<channel>, P, C)."""

    def apply(self, params: Any) -> None:
        """Change the twin's physical parameters in place."""

    def setpoint(self, t: Any, n: int) -> Any:
        """Servo setpoint offset (steps, n) rad, or None."""

    def disturbance(self, t: Any, n: int) -> Any:
        """External joint torque (steps, n) N·m on the link side, or None."""

    def corrupt(self, channels: dict, t: Any, rngs: list) -> None:
        """Corrupt recorded channels (name -> (cycles, samples)) in place."""


kind("fault", "a physical or sensor fault model of the digital twin", FaultModel)
