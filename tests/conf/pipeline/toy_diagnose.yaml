name: toy_diagnose
stages:
  acquire: toy.make
  baseline: toy.double
  detect: toy.judge
  diagnose: toy_ui.diagnose
follow_ups:
  detect:
    - {when: fault_detected, run: diagnose}
