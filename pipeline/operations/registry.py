"""The edge classifier as an MLflow Model: logged with each training run, loadable by URI.

``mlflow.pyfunc.load_model("models:/ec-tsptw20@champion")`` gives a model whose
``predict`` takes a table with one row per instance, columns ``instance``
(the instance as rex's JSON dict, see :mod:`rex.problems.io`) and ``routes``
(a JSON list of routes), and answers one JSON list per row: the class name of
every edge, one list per vehicle route. The model is logged with a one-row input
example of its problem.
:func:`load_registered_classifier` hands back the plain
:class:`~rex.model.EdgeClassifier` inside (used by retraining and by
``rex explain --classifier models:/...``).
"""

from __future__ import annotations

import contextlib
import json
import logging
import warnings
from pathlib import Path

import mlflow.pyfunc

ARTIFACT = "classifier"


# MLflow asks every PythonModel subclass for type hints on predict, under its own "once" filter
# (so no filter of ours reaches it); this model takes a table of JSON strings, validated by its
# logged signature, so the notice is recorded and dropped here, where the class is made
with warnings.catch_warnings(record=True):

    class RexClassifierModel(mlflow.pyfunc.PythonModel):
        """pyfunc wrapper of a saved rex classifier (``classifier.pt``)."""

        def load_context(self, context) -> None:
            from rex.model import load_classifier

            self.classifier = load_classifier(context.artifacts[ARTIFACT])

        def predict(self, context, model_input, params=None):
            """Label sequences of every row's routes (JSON strings, one per row)."""
            import numpy as np

            from rex.model import classify, examples_from_many
            from rex.problems import instance_from_dict
            from rex.problems.compared import CLASS_NAMES

            rows = (
                model_input.to_dict("records") if hasattr(model_input, "to_dict") else model_input
            )
            instances, route_sets = [], []
            for row in rows:
                data = (
                    json.loads(row["instance"])
                    if isinstance(row["instance"], str)
                    else row["instance"]
                )
                data = {k: (np.asarray(v) if isinstance(v, list) else v) for k, v in data.items()}
                instances.append(instance_from_dict(data))
                route_sets.append(
                    json.loads(row["routes"]) if isinstance(row["routes"], str) else row["routes"]
                )
            examples = examples_from_many(
                instances, route_sets, join_vehicles=self.classifier.config.join_vehicles
            )
            found = classify(self.classifier, examples)
            names = CLASS_NAMES[self.classifier.config.problem]
            # class names, one list per vehicle route: what a reader of the answer needs
            return [
                json.dumps([[names[int(y)] for y in labels] for labels in f.labels]) for f in found
            ]


def log_classifier_model(run_id: str, classifier: Path, class_names, artifact_path: str = "model"):
    """Log ``classifier`` as a pyfunc model (with a signature) in run ``run_id``.

    Returns its model URI and model id (a registry server needs both to register it).
    """
    import torch
    from mlflow.models import ModelSignature
    from mlflow.types import ColSpec, Schema

    signature = ModelSignature(
        inputs=Schema([ColSpec("string", "instance"), ColSpec("string", "routes")]),
        outputs=Schema([ColSpec("string")]),
    )
    with mlflow.start_run(run_id=run_id), _quiet("mlflow.pyfunc", "mlflow.models"):
        info = mlflow.pyfunc.log_model(
            name=artifact_path,
            python_model=RexClassifierModel(),
            artifacts={ARTIFACT: str(classifier)},
            signature=signature,
            input_example=input_example(classifier),
            # pinned here: inferring requirements would import and probe the whole environment
            pip_requirements=[f"torch=={torch.__version__.split('+')[0]}", "numpy", "rex"],
            metadata={"class_names": list(class_names)},
        )
    return info.model_uri, info.model_id


@contextlib.contextmanager
def _quiet(*loggers: str):
    """Hold ``loggers`` at ERROR for the block: MLflow's notices while it logs a model.

    It warns on every log that a Python model object is serialised with CloudPickle
    (the model is rex's own class, loaded by rex) and says that it validates the input
    example; a failed validation still raises.
    """
    saved = {name: logging.getLogger(name).level for name in loggers}
    for name in loggers:
        logging.getLogger(name).setLevel(logging.ERROR)
    try:
        yield
    finally:
        for name, level in saved.items():
            logging.getLogger(name).setLevel(level)


def input_example(classifier: Path):
    """A one-row input of the classifier's problem (a small instance and its solved route),
    logged with the model: what the README's and the UI's call examples show."""
    import pandas as pd

    from rex.model import load_classifier
    from rex.problems import generate
    from rex.solvers import make_solver

    problem = load_classifier(classifier).config.problem
    instance = generate(problem, 6, 0)
    routes = make_solver("pyvrp", iterations=20).solve(instance).routes
    data = {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in instance.to_dict().items()}
    return pd.DataFrame(
        {"instance": [json.dumps(data)], "routes": [json.dumps([list(r) for r in routes])]}
    )


def load_registered_classifier(uri: str):
    """The :class:`~rex.model.EdgeClassifier` of an MLflow model URI (``models:/name@alias``)."""
    from mlflow.exceptions import MlflowException

    from pipeline.operations.tracking import tracking_uri
    from rex.errors import RexError

    # the store every rex command uses (the quickstart's mlruns/mlflow.db unless told
    # otherwise); a missing one is an error, never a new empty store in the current directory
    mlflow.set_tracking_uri(tracking_uri(None, create=False))
    try:
        model = mlflow.pyfunc.load_model(uri)
    except (MlflowException, OSError) as exc:
        raise RexError(
            f"cannot load the MLflow model {uri!r}: {str(exc).splitlines()[0]}"
        ) from None
    inner = model.unwrap_python_model()
    if not isinstance(inner, RexClassifierModel):
        raise RexError(f"{uri!r} is not a rex classifier model")
    return inner.classifier
