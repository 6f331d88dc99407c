"""Entry-point module: importing it registers the sim plugin's stages and components."""

from robodiag_sim import acquire, faults  # noqa: F401  (registers sim.acquire*, fault models)
