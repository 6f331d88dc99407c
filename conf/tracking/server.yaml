# A shared MLflow tracking server (`mlflow server ... --serve-artifacts`, e.g. on PostgreSQL),
# or its PostgreSQL database. Its URI is read from the local file tracking.uri_file
# (`uri: http://host:5000`, written once per machine) unless tracking.uri is given.
backend: server
