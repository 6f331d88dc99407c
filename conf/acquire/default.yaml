# How many cycles the twin simulates, and from which seed (per-cycle seeds are derived from
# it, per artifact stream: another seed gives held-out cycles). `path`: load a Recording NPZ
# instead of simulating. Robot configs override cycles/reference_cycles.
cycles: 4
reference_cycles: 30
seed: 0
path: null
max_memory_gb: null  # memory the acquire stages may use (GiB); null: half of what is available
evaluation:
  original: 30
  current: 10
  joints: [1, 2, 3, 4, 5, 6]
# Diagnostic operations (paper 001 §3.2.1: the evaluation task's sweep of `joints`, null = the
# task's own): `operations` per class (an integer or {class: count}) to train and evaluate the
# classifier, `current` of the robot under `fault` for diagnose. The robot config names the
# classes: class name -> fault config (e.g. - /fault@acquire.diagnostic.classes.normal: none).
diagnostic:
  operations: 120
  current: 3
  joints: null
  classes: {}
