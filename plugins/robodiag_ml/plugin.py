"""Entry-point module: importing it registers the ml plugin's stages and components."""

from robodiag_ml import classifiers, features, stages  # noqa: F401  (registration side effects)
