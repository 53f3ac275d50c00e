"""Operating trained models: the MLflow store, the registry, shipping, retraining and the report."""
