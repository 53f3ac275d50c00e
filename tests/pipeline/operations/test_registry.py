"""The registered classifier is a real MLflow Model: pyfunc loads it by URI and classifies routes."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("torch")
mlflow = pytest.importorskip("mlflow")

from mlflow.tracking import MlflowClient  # noqa: E402

from pipeline.dataset.shards import iter_dataset  # noqa: E402
from pipeline.operations.registry import load_registered_classifier  # noqa: E402
from rex.errors import RexError  # noqa: E402
from rex.model import classify, examples_from_routes, load_classifier  # noqa: E402
from tests.pipeline.conftest import train_tiny  # noqa: E402

pytestmark = pytest.mark.mlflow


@pytest.fixture(scope="module")
def registered(tiny_dataset, tmp_path_factory):
    run = train_tiny(tiny_dataset, tmp_path_factory.mktemp("registry"))
    return run, run.tracking_uri


def test_pyfunc_loads_the_registered_model_and_classifies_routes(registered, tiny_dataset):
    """The registered pyfunc loads with a signature and labels routes as the classifier does."""
    import pandas as pd

    run, uri = registered
    mlflow.set_tracking_uri(uri)
    model = mlflow.pyfunc.load_model(f"models:/{run.registered_model}/{run.model_version}")
    assert model.metadata.signature is not None
    assert model.metadata.metadata["class_names"] == ["route_length", "time_window"]
    samples = list(iter_dataset(tiny_dataset / "test"))[:3]
    table = pd.DataFrame(
        {
            "instance": [
                json.dumps(
                    {
                        k: (v.tolist() if hasattr(v, "tolist") else v)
                        for k, v in s.instance.to_dict().items()
                    }
                )
                for s in samples
            ],
            "routes": [json.dumps([list(r) for r in s.routes]) for s in samples],
        }
    )
    answers = [json.loads(a) for a in model.predict(table)]
    local = load_classifier(run.classifier)
    expected = classify(local, [examples_from_routes(s.instance, s.routes) for s in samples])
    names = ("route_length", "time_window")
    assert answers == [[[names[y] for y in x.tolist()] for x in e.labels] for e in expected]


def test_an_alias_uri_gives_the_plain_classifier(registered):
    """A models:/ alias URI loads the classifier; a bad one is an error saying so."""
    run, uri = registered
    mlflow.set_tracking_uri(uri)
    MlflowClient(uri).set_registered_model_alias(
        run.registered_model, "champion", run.model_version
    )
    classifier = load_registered_classifier(f"models:/{run.registered_model}@champion")
    assert classifier.config.problem == "tsptw"
    with pytest.raises(RexError, match="cannot load the MLflow model"):
        load_registered_classifier(f"models:/{run.registered_model}@nope")


def test_rex_explain_takes_a_models_uri(registered, monkeypatch, capsys):
    """rex explain classifies with a model given by its models:/ URI."""
    from rex.cli import main

    run, uri = registered
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    MlflowClient(uri).set_registered_model_alias(
        run.registered_model, "champion", run.model_version
    )
    code = main(
        [
            "explain",
            "--problem",
            "tsptw",
            "--customers",
            "8",
            "--seed",
            "2",
            "--step",
            "2",
            "--node",
            "5",
            "--classifier",
            f"models:/{run.registered_model}@champion",
            "--json",
            "--no-picture",
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["actual"]["intentions"]
    code = main(
        [
            "explain",
            "--problem",
            "cvrp",
            "--customers",
            "8",
            "--seed",
            "2",
            "--step",
            "1",
            "--node",
            "3",
            "--classifier",
            f"models:/{run.registered_model}@champion",
            "--no-picture",
        ]
    )
    assert code == 2 and "trained on tsptw, the routes are cvrp" in capsys.readouterr().err


def test_the_first_version_is_the_champion_and_its_input_example_runs(registered):
    """After one training ``models:/NAME@champion`` loads, and the logged example predicts names."""
    run, uri = registered
    mlflow.set_tracking_uri(uri)
    model = mlflow.pyfunc.load_model(f"models:/{run.registered_model}@champion")
    example = model.input_example
    assert list(example.columns) == ["instance", "routes"] and len(example) == 1
    answer = json.loads(model.predict(example)[0])
    assert answer and all(y in ("route_length", "time_window") for route in answer for y in route)


def test_a_models_uri_without_a_store_creates_none(tmp_path, monkeypatch, capsys):
    """``rex explain --classifier models:/...`` where no store exists: one line, no new store."""
    from rex.cli import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    code = main(
        ["explain", "--problem", "tsptw", "--customers", "6", "--step", "1", "--node", "2",
         "--classifier", "models:/ec-tsptw20@champion", "--no-picture"]
    )  # fmt: skip
    assert code == 2 and "no MLflow store at" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
