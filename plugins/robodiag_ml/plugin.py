"""Entry-point module: the ml plugin's kinds, config groups, stages and components."""

from robodiag.registry import config_group
from robodiag_ml import (  # noqa: F401  (registrations)
    boosting,
    classifiers,
    contracts,
    features,
    fleet_stages,
    kinds,
    selection,
    stages,
    statistics,
    sweep_features,
)
from robodiag_ml.settings import DiagnoseSettings, EvaluateSettings, TrainSettings

config_group("features", kind="features", default="channel_stats")
config_group("classifier", kind="classifier", default="svm_ovo")
config_group("train", schema=TrainSettings)
config_group("evaluate", schema=EvaluateSettings)
config_group("diagnose", schema=DiagnoseSettings)
