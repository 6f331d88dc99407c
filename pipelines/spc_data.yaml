# PCA-SPC detection (paper 001) on real logs: io.acquire reads the data source chosen by
# data= (normal runs -> reference, the others -> recordings), then the spc baseline and detect.
name: spc_data
description: data-driven detection (PCA-SPC) on real logs read by a data source (data=)
stages:
  acquire: io.acquire
  baseline: spc.baseline
  detect: spc.detect
  # a unit over time and the fleet worst first, from the store (robot.unit)
  history: fleet.history
  fleet: fleet.view
