"""Entry-point module: importing it registers the spc plugin's stages and components."""

from robodiag_spc import (  # noqa: F401
    charts,
    kinds,  # noqa: F401  (the kinds it declares)
    preprocess,
    projection,
    rules,
    stages,
)
