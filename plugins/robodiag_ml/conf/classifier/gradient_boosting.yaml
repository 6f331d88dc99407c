# Gradient-boosted trees (robodiag_ml/boosting.py), seeded.
name: gradient_boosting
n_estimators: 200
learning_rate: 0.1
max_depth: 3
subsample: 1.0
min_samples_leaf: 1
seed: 0
