# Model choice inside the training data (robodiag_ml/selection.py): every candidate is scored
# by a seeded stratified inner cross-validation of the training operations only; the earliest
# candidate within one standard error of the best mean macro F1 is refitted on them (rule:
# best takes the highest). Inside ml.evaluate's folds: nested CV.
name: nested_selection
candidates:
  - {name: random_forest, n_estimators: 500, seed: 0}
  - {name: gradient_boosting, n_estimators: 200, seed: 0}
inner_folds: 3
scoring: f1_macro
rule: one_standard_error
seed: 0
