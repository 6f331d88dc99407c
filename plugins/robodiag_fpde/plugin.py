"""Entry-point module: importing it registers the fpde plugin's stages and components."""

from robodiag_fpde import (  # noqa: F401  (imported for their registrations)
    bounds_dynamic,
    bounds_kinematic,
    interval_filter,
    reaction,
    reasoning,
    sensors,
    stages,
)
