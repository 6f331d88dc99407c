name: random_forest
n_estimators: 200
max_depth: null
seed: 0
