name: toy
stages:
  acquire: toy.make
  baseline: toy.double
  detect: toy.judge
  train: toy.fail
  report: toy.after
follow_ups:
  detect:
    - {when: fault_detected, run: diagnose}
    - {when: schedule.health_due, run: report}
