"""Entry-point module: importing it registers the sim plugin's stages and components."""

from robodiag_sim import acquire, diagnostic, faults, scenarios  # noqa: F401  (stages, faults)
