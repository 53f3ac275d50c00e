"""Shared fixtures: a tiny labelled TSPTW dataset (in-process, no Ray) and a real mlflow server."""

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

from pipeline.dataset.card import write_card
from pipeline.dataset.config import load_config
from pipeline.dataset.samples import ShardTools, make_shard, missing_shards, save_shard
from tests.conftest import run_watching_torch

TINY = [
    "problem=tsptw",
    "customers=8",
    "splits.train=24",
    "splits.val=6",
    "splits.test=6",
    "splits.cf=4",
    "shard_size=6",
    "route_solver.options.solution_limit=30",
]

# TSPTW-10 draws of which some counterfactuals must skip customers
CF_TSPTW = [
    "problem=tsptw",
    "customers=10",
    "splits.train=1",
    "splits.val=1",
    "splits.test=12",
    "splits.cf=12",
    "shard_size=12",
    "route_solver.options.solution_limit=30",
]

# a classifier small enough to train in a second or two
TINY_MODEL = ["model.hidden=16", "model.heads=2", "model.feedforward=16", "optim.batch_size=8"]


def train_tiny(dataset, directory: Path, epochs: int = 1, name: str = "run"):
    """A tiny EC_ce trained on ``dataset`` into ``directory/name``, tracked in
    ``directory/mlflow.db`` (its URI is the result's ``tracking_uri``)."""
    from pipeline.training.config import load_train_config
    from pipeline.training.train import train

    uri = f"sqlite:///{directory}/mlflow.db"
    config = load_train_config(
        "configs/model/ec_ce.yaml",
        [*TINY_MODEL, f"trainer.max_epochs={epochs}", f"output={directory}/{name}",
         f"tracking.uri={uri}"],
    )  # fmt: skip
    return train(config, dataset)


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """Directory of a verified 24/6/6/4 TSPTW-8 dataset."""
    root = tmp_path_factory.mktemp("tiny") / "tsptw8"
    config = load_config(None, [*TINY, f"output={root}"])
    tools = ShardTools.for_config(config)
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index, tools))
    write_card(config)
    return root


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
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


def pid_alive(pid: int) -> bool:
    """Whether ``pid`` is a live (not zombie) process."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def default_sigint() -> None:
    """``preexec_fn`` for a job a test stops with Ctrl-C: SIGINT back to its default.

    A shell starts background jobs with SIGINT ignored, and children inherit that; Python
    then installs no KeyboardInterrupt handler, and a Ctrl-C test would wait for nothing.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


# a TSPTW-8 dataset of 5 shards (train 2, val 1, test 1, cf 1): the dataset-job tests' size
SMALL_TSPTW8 = [
    "problem=tsptw",
    "customers=8",
    "splits.train=4",
    "splits.val=2",
    "splits.test=2",
    "splits.cf=2",
    "shard_size=2",
    "route_solver.options.solution_limit=30",
]


def run_job_watching_torch(argv: list[str]) -> tuple[int | None, bool, str]:
    """Run ``jobs/<job>.py`` (``argv[0]``) in a fresh interpreter: its exit status, whether it
    had imported torch by then, and its stderr (for checks that bad input fails fast)."""
    return run_watching_torch(
        f"import runpy\nsys.argv = {argv!r}\nrunpy.run_path(sys.argv[0], run_name='__main__')"
    )
