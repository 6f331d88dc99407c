# @package _global_
# Data-only robot: the wrist force/torque sensor of the UCI "Robot Execution Failures"
# data set, learning problem LP2 (failures in transfer of a part).
# No kinematic description (no joints, no file): only data-driven stages run on it
# (pipeline data_diagnosis: operations from the data source, train/evaluate from the
# diagnosis wing); a stage that needs a robot model says so.
defaults:
  - /data: uci_lp2
  - override /pipeline: data_diagnosis
  - _self_

robot:
  name: uci_lp2
  channels: [Fx, Fy, Fz, Tx, Ty, Tz]
  classes: [normal, front_col, back_col, right_col, left_col]

# Diagnosis wing settings: stratified, seeded k-fold cross-validation, k = min(5, smallest
# class), and in the same folds the plain baseline: the 90 raw values
# standardised + SVC (evaluate.baseline: raw).
evaluate:
  cv_folds: 5
  baseline: raw

# Features: mean, std, min, max, rms, ptp of each channel (36), chosen by cross-validation on
# the other four learning problems only (tests/bench_io_uci.py: of three candidate sets fixed
# beforehand, the best mean CV accuracy on the others; it is this set for every problem).
features:
  stats: [mean, std, min, max, rms, ptp]
