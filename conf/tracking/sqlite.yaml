# Embedded MLflow store: a SQLite file and an artifact folder under outputs/ (no server needed).
backend: sqlite
path: outputs/mlflow.db
artifacts: outputs/mlartifacts
experiment: robodiag
