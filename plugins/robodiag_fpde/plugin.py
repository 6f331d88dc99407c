"""Entry-point module: importing it registers the fpde plugin's stages and components."""

from robodiag_fpde import (  # noqa: F401  (imported for their registrations)
    bounds_dynamic,
    bounds_kinematic,
    interval_filter,
    kinds,  # noqa: F401  (the kinds it declares)
    reaction,
    reasoning,
    sensors,
    stages,
)
