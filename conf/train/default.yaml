# ml.train: seeded stratified split of the labelled operations (paper 001 §4.3: 120 per class,
# 75/25); the model is registered in MLflow as `model_name` (null: robodiag-<robot>) and
# alias `alias` moves to it only when it beats the alias holder on `metric` (validation).
test_size: 0.25
seed: 0
classes: null      # null: every class in the data; or a list (each must have operations)
metric: accuracy   # accuracy | macro_f1
model_name: null
alias: champion
