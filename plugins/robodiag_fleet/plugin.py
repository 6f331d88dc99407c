"""Entry-point module: the fleet plugin's stages and its ``fleet_view`` settings group."""

from robodiag.registry import config_group
from robodiag_fleet import stages  # noqa: F401  (imported for its registrations)
from robodiag_fleet.settings import FleetViewSettings

config_group("fleet_view", schema=FleetViewSettings)
