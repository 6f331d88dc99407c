# PCA-SPC (paper 001): Xbar-R charts with Nelson rules for detection, diagnosis of the joint
# detection named (features of its diagnostic operation, relative to the unit's commissioning
# operations; a classifier trained on a fleet of units, calibrated, with an honest unknown), and
# fuzzy RHI for health.
name: spc
description: data-driven detection (PCA, Xbar-R, Nelson rules), fleet-trained diagnosis and health evaluation (fuzzy RHI)
stages:
  acquire: sim.acquire
  baseline: spc.baseline
  detect: spc.detect
  acquire_evaluation: sim.acquire_evaluation
  health_baseline: health.baseline
  health: health.evaluate
  acquire_fleet: sim.acquire_fleet
  acquire_current: sim.acquire_diagnostic_current
  train: ml.fleet_train
  evaluate: ml.fleet_evaluate
  model: ml.registered_model
  diagnose: ml.fleet_diagnose
  # paper 001 Tables 4-6 on one unit (the same unit in training and test):
  # +stage=paper_evaluate features=drv90l_joint5 classifier=svm_ovo
  paper_operations: sim.acquire_diagnostic
  paper_evaluate: ml.evaluate
  feed: live.feed
  publish: live.publish
  monitor: spc.monitor
  # a unit over time and the fleet worst first, from the store (robot.unit)
  history: fleet.history
  fleet: fleet.view
# After detection (paper 001 Fig. 1): an alarm leads to diagnosis of the joint detection named
# (never training: a missing model is reported with the command that trains it); otherwise
# health evaluation runs once schedule.work_hours reaches schedule.health_every_work_hours.
follow_ups:
  detect:
    - {when: fault_detected, run: diagnose,
       with: {acquire.diagnostic.joints: most_responsible_joint, diagnose.alarm: fault_detected}}
    - {when: schedule.health_due, run: health}
