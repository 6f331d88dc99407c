"""Entry-point module: the health plugin's kinds, config groups, stages and components."""

from robodiag.registry import config_group
from robodiag_health import kinds, mamdani, overlap, stages  # noqa: F401  (registrations)
from robodiag_health.settings import HealthSettings

config_group("fuzzy", kind="fuzzy", default="rhi_monotone")
config_group("health", schema=HealthSettings)
