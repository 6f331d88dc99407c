"""Entry-point module: importing it registers the spc plugin's stages and components."""

from robodiag_spc import charts, preprocess, projection, rules, stages  # noqa: F401
