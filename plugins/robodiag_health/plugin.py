"""Entry-point module: importing it registers the health plugin's stages and components."""

from robodiag_health import mamdani, overlap, stages  # noqa: F401  (registration side effects)
