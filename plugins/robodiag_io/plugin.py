"""Entry-point module: importing it registers the io plugin's stages and components."""

from robodiag_io import rosbag, stages, tabular, uci  # noqa: F401  (sources, stages)
