"""Training logs to a real ``mlflow server`` on 127.0.0.1 (artifacts proxied over HTTP)."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")
pytest.importorskip("mlflow")

from mlflow.tracking import MlflowClient

from pipeline.training.config import load_train_config
from pipeline.training.train import train
from tests.pipeline.conftest import TINY_MODEL

pytestmark = pytest.mark.mlflow


def test_a_training_run_lands_on_the_server_with_its_artifacts(
    mlflow_server, tiny_dataset, tmp_path
):
    """A training logged to an MLflow server lands there with its artifacts."""
    url, root = mlflow_server
    config = load_train_config(
        "configs/model/ec_cbce.yaml",
        [*TINY_MODEL, "trainer.max_epochs=1", f"output={tmp_path}/run", f"tracking.uri={url}"],
    )
    result = train(config, tiny_dataset)
    client = MlflowClient(url)
    run = client.get_run(result.run_id)
    assert run.data.params["loss.name"] == "cbce"
    assert "val_macro_f1_pct" in run.data.metrics
    # the checkpoint went over HTTP into the server's artifact destination
    stored = list((root / "artifacts").rglob("best.ckpt"))
    assert len(stored) == 1 and stored[0].stat().st_size > 0
    assert (
        client.get_model_version(result.registered_model, result.model_version).run_id
        == run.info.run_id
    )
