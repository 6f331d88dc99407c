# ml.evaluate: scores on held-out operations. cv_folds 0: one seeded stratified holdout of
# test_size; cv_folds k >= 2: seeded stratified k-fold (every operation tested once). Features
# and classifier are fitted inside each training fold only.
test_size: 0.25
cv_folds: 0
seed: 0
classes: null
baseline: none           # raw: also standardised SVC on the flattened raw samples, same folds
baseline_channels: null  # null: the features' channels
importance_repeats: 10   # permutation importance repeats per fold (0: off)
plots: true
