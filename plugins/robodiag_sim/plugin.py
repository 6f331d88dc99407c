"""Entry-point module: importing it registers the sim plugin's stages and components."""

from robodiag_sim import (  # noqa: F401  (stages, fault models)
    acquire,
    faults,
    kinds,  # noqa: F401  (the kinds it declares)
    scenarios,
)
