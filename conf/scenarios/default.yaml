# Seeded random fault scenarios for +stage=evaluate (stage sim.scenarios; see its docstring for
# the draws within each kind). Weights are relative. Onsets are seconds into the task.
count: 240
seed: 7
onset_min: 0.3
onset_max: 4.2
mix:
  healthy: 0.2
  joint: 0.2
  link: 0.15
  sensor: 0.15
  multiple: 0.15
  simultaneous: 0.15
