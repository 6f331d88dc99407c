"""Entry-point module: the io plugin's kind, config group, stages and sources."""

from robodiag.registry import config_group
from robodiag_io import kinds, rosbag, stages, tabular, uci  # noqa: F401  (registrations)

config_group("data", kind="source", default=None)  # a robot config selects its channel map
