# PCA-SPC (paper 001): Xbar-R charts with Nelson rules for detection, one-vs-one SVM diagnosis
# (features of the diagnostic operations), fuzzy RHI for health.
name: spc
description: data-driven detection (PCA, Xbar-R, Nelson rules) and health evaluation (fuzzy RHI)
stages:
  acquire: sim.acquire
  baseline: spc.baseline
  detect: spc.detect
  acquire_evaluation: sim.acquire_evaluation
  health_baseline: health.baseline
  health: health.evaluate
  acquire_diagnostic: sim.acquire_diagnostic
  acquire_current: sim.acquire_diagnostic_current
  train: ml.train
  evaluate: ml.evaluate
  diagnose: ml.diagnose
  feed: live.feed
  publish: live.publish
  monitor: spc.monitor
# After detection (paper 001 Fig. 1): an alarm leads to diagnosis; otherwise health evaluation
# runs once schedule.work_hours reaches schedule.health_every_work_hours (or on +stage=health).
follow_ups:
  detect:
    - {when: fault_detected, run: diagnose}
    - {when: schedule.health_due, run: health}
