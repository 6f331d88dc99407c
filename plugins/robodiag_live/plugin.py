"""Entry-point module: the live plugin's kinds, config groups, sources, session and stages."""

from robodiag.registry import config_group
from robodiag_live import (  # noqa: F401  (imported for their registrations)
    kinds,
    mqtt,
    opcua,
    session,
    stages,
    twin,
)
from robodiag_live.settings import MonitorSettings

config_group("live", kind="live_source", default="twin")
config_group("monitor", schema=MonitorSettings)
