"""Entry-point module: the spc plugin's kinds, config groups, stages and components."""

from robodiag.registry import config_group
from robodiag_spc import (  # noqa: F401  (imported for their registrations)
    charts,
    kinds,
    monitor,
    preprocess,
    projection,
    rules,
    stages,
)
from robodiag_spc.settings import SpcSettings

config_group("preprocess", kind="preprocess", default="spc_channels")
config_group("projection", kind="projection", default="pca")
config_group("chart", kind="chart", default="xbar_r")
config_group("rules", kind="rules", default="nelson")
config_group("spc", schema=SpcSettings)
