# ml.diagnose: the registered model (robodiag-<robot>, see train) to classify the current
# robot's diagnostic operations with: by alias, or by version when model_version is set.
model_alias: champion
model_version: null
