"""Entry-point module: importing it registers the health plugin's stages and components."""

from robodiag_health import (  # noqa: F401  (registration side effects)
    kinds,  # noqa: F401  (the kinds it declares)
    mamdani,
    overlap,
    stages,
)
