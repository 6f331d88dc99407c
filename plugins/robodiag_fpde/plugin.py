"""Entry-point module: the fpde plugin's kinds, config groups, stages and components."""

from robodiag.registry import config_group
from robodiag_fpde import (  # noqa: F401  (imported for their registrations)
    bounds_dynamic,
    bounds_kinematic,
    interval_filter,
    kinds,
    monitor,
    reaction,
    reasoning,
    sensors,
    stages,
)
from robodiag_fpde.settings import FpdeSettings

config_group("bounds", kind="bounds", default="kinematic")
config_group("filter", kind="filter", default="interval")
config_group("reaction", kind="reaction", default="default")
config_group("fpde", schema=FpdeSettings)
