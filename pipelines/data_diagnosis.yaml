# Diagnosis on real labelled logs: io.operations reads every labelled run of the data source
# (data=) as `operations`; the diagnosis wing (robodiag_ml) trains and evaluates on them.
name: data_diagnosis
description: fault classification on real labelled logs (data source + features + classifier)
stages:
  acquire: io.operations
  train: ml.train
  evaluate: ml.evaluate
  # a unit over time and the fleet worst first, from the store (robot.unit)
  history: fleet.history
  fleet: fleet.view
