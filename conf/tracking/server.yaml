# A shared MLflow tracking server, e.g. `mlflow server --backend-store-uri sqlite:///mlflow.db`.
backend: server
uri: http://127.0.0.1:5000
