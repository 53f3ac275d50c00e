"""Training logs to a real ``mlflow server`` on 127.0.0.1 (artifacts proxied over HTTP)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("mlflow")

from mlflow.tracking import MlflowClient

from pipeline.train_config import load_train_config
from pipeline.training import train
from tests.pipeline.conftest import TINY_MODEL

pytestmark = pytest.mark.slow


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def mlflow_server(tmp_path_factory):
    """A real tracking server with a SQLite backend and a proxied artifact store."""
    root = tmp_path_factory.mktemp("server")
    port = free_port()
    mlflow_bin = Path(sys.executable).with_name("mlflow")
    env = {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
    proc = subprocess.Popen(
        [
            str(mlflow_bin),
            "server",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--workers",
            "1",
            "--backend-store-uri",
            f"sqlite:///{root}/server.db",
            "--artifacts-destination",
            str(root / "artifacts"),
        ],
        stdout=open(root / "server.log", "w"),
        stderr=subprocess.STDOUT,
        env=env,
        start_new_session=True,
    )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while True:
        try:
            with urllib.request.urlopen(f"{url}/health", timeout=2) as answer:
                if answer.status == 200:
                    break
        except OSError:
            pass
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"mlflow server did not start: {(root / 'server.log').read_text()[-2000:]}")
        time.sleep(0.5)
    yield url, root
    os.killpg(proc.pid, signal.SIGTERM)  # only the server we started (its own session)
    proc.wait(timeout=30)


def test_a_training_run_lands_on_the_server_with_its_artifacts(
    mlflow_server, tiny_dataset, tmp_path
):
    url, root = mlflow_server
    config = load_train_config(
        "configs/model/ec_cbce.yaml",
        [*TINY_MODEL, "trainer.max_epochs=1", f"output={tmp_path}/run", f"tracking.uri={url}"],
    )
    result = train(config, tiny_dataset)
    client = MlflowClient(url)
    run = client.get_run(result.run_id)
    assert run.data.params["loss.name"] == "cbce"
    assert "val_macro_f1" in run.data.metrics
    # the checkpoint went over HTTP into the server's artifact destination
    stored = list((root / "artifacts").rglob("best.ckpt"))
    assert len(stored) == 1 and stored[0].stat().st_size > 0
    assert (
        client.get_model_version(result.registered_model, result.model_version).run_id
        == run.info.run_id
    )
