# @package _global_
# Data-only robot: the wrist force/torque sensor of the UCI "Robot Execution Failures"
# data set, learning problem LP3 (position of part after a transfer failure).
# No kinematic description (no joints, no file): only data-driven stages run on it
# (pipeline data_diagnosis: operations from the data source, train/evaluate from the
# diagnosis wing); a stage that needs a robot model says so.
defaults:
  - /data: uci_lp3
  - override /pipeline: data_diagnosis
  - _self_

robot:
  name: uci_lp3
  channels: [Fx, Fy, Fz, Tx, Ty, Tz]
  classes: [ok, slightly_moved, moved, lost]

# Diagnosis wing settings: stratified, seeded k-fold cross-validation, k = min(5, smallest
# class; LP3's lost has 3 instances), and in the same folds the plain baseline: the 90 raw values
# standardised + SVC (evaluate.baseline: raw).
evaluate:
  cv_folds: 3
  baseline: raw

# Features: mean, std, min, max, rms, ptp of each channel (36), chosen by cross-validation on
# the other four learning problems only (tests/bench_io_uci.py: of three candidate sets fixed
# beforehand, the best mean CV accuracy on the others; it is this set for every problem).
features:
  stats: [mean, std, min, max, rms, ptp]
