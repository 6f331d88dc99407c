# @package _global_
# Data-only robot: the wrist force/torque sensor of the UCI "Robot Execution Failures"
# data set, learning problem LP4 (failures in approach to ungrasp position).
# No kinematic description (no joints, no file): only data-driven stages run on it
# (pipeline data_diagnosis: operations from the data source, train/evaluate from the
# diagnosis wing); a stage that needs a robot model says so.
defaults:
  - /data: uci_lp4
  - override /pipeline: data_diagnosis
  - override /features: channel_statistics
  - override /classifier: nested_selection
  - _self_

robot:
  name: uci_lp4
  unit: null  # the asset id of one robot of this type: robot.unit=<id>
  channels: [Fx, Fy, Fz, Tx, Ty, Tz]
  classes: [normal, collision, obstruction]

# Diagnosis wing settings (docs/uci.md): the per-channel statistics (mean, std, min, max, rms,
# ptp, skew, kurtosis, slope, first, last of each of the 6 channels: 66 features) and the
# classifier chosen by nested cross-validation: inside each outer training fold, a stratified
# 3-fold inner cross-validation picks the random forest (500 trees) or gradient boosting by
# macro F1. The outer folds are StratifiedKFold(k=5, shuffle, random_state=0), and in the
# same folds the baseline: a 500-tree random forest on the same 66 statistics.
evaluate:
  cv_folds: 5
  baseline: stats_forest
  importance_repeats: 0  # permutation importance off (evaluate.importance_repeats=10 turns it on)
