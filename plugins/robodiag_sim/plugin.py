"""Entry-point module: the sim plugin's kinds, config groups, stages and components."""

from robodiag.registry import config_group, robot_section
from robodiag_sim import acquire, diagnostic, faults, fleet, kinds, scenarios  # noqa: F401
from robodiag_sim.settings import (
    AcquireSettings,
    FaultSettings,
    FleetSettings,
    ScenarioSettings,
    SensorsSettings,
    TwinSettings,
)

config_group("acquire", schema=AcquireSettings)
config_group("fault", schema=FaultSettings, default="none")
config_group("sensors", schema=SensorsSettings, default=None)  # the robot config picks it
config_group("scenarios", schema=ScenarioSettings)
config_group("fleet", schema=FleetSettings)
robot_section("twin", TwinSettings)  # robot.twin: only the twin reads it
