"""Scale-out layer (Ray actors, shards, training, tracking) built on :mod:`rex`."""

import warnings as _warnings

# MLflow asks every PythonModel for type hints on predict (to validate inputs by them), its own
# models included, whenever mlflow.pyfunc is first imported; rex's model takes a table of JSON
# strings, validated by its logged signature instead, so the notice says nothing to a user
_warnings.filterwarnings("ignore", message=".*Add type hints to the `predict` method")
