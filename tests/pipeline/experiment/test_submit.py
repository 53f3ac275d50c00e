"""The experiment submitted with ``ray job submit`` to a real Ray head: it writes under --root."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pipeline.ray_watchdog import descendants

pytestmark = [pytest.mark.slow, pytest.mark.ray, pytest.mark.training]

REPO = Path(__file__).resolve().parents[3]


def free_port() -> int:
    """A TCP port nothing listens on now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture
def ray_head():
    """A Ray head of its own (``ray start --head --block``), every port free-chosen; on teardown
    its process tree, and only that, is killed (``ray stop`` would stop every Ray here)."""
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    env.pop("REX_COMMIT", None)
    env.pop("RAY_ADDRESS", None)
    subprocess.run(
        ["ray", "get-auth-token", "--generate"], env=env, capture_output=True, timeout=60
    )
    dashboard = free_port()
    head = subprocess.Popen(
        ["ray", "start", "--head", "--block", "--num-cpus=2", "--disable-usage-stats",
         f"--port={free_port()}", "--dashboard-host=127.0.0.1", f"--dashboard-port={dashboard}",
         f"--dashboard-agent-listen-port={free_port()}", f"--ray-client-server-port={free_port()}"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
    )  # fmt: skip
    address = f"http://127.0.0.1:{dashboard}"
    try:
        deadline = time.monotonic() + 180
        while True:
            listed = subprocess.run(
                ["ray", "job", "list", "--address", address],
                env=env,
                capture_output=True,
                timeout=60,
            )
            if listed.returncode == 0:
                break
            assert head.poll() is None, head.stderr.read().decode()[-2000:]
            assert time.monotonic() < deadline, "the Ray head did not answer in 3 minutes"
            time.sleep(2)
        yield address, env
    finally:
        tree = [head.pid, *descendants(head.pid)]
        for pid in tree:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        head.wait(timeout=60)


def test_a_submitted_experiment_writes_under_its_root_and_records_its_commit(tmp_path, ray_head):
    """Submitted with --working-dir and --root: datasets, runs and tables land in the root, and
    the shards and the training record the root's commit (Ray's copy has no .git)."""
    address, env = ray_head
    root = tmp_path / "checkout"
    shutil.copytree(REPO / "configs", root / "configs")
    data = yaml.safe_load((REPO / "configs/experiments/tiny.yaml").read_text())
    del data["datasets"]["tsptw12"], data["sizes"]
    data["datasets"]["tsptw8"]["overrides"] += ["splits.train=24"]
    data["tables"]["tsptw8"].update(variants=["ec_ce"], baselines=["lkh"], baseline_limit=4)
    data["train_overrides"] = [
        "trainer.max_epochs=1" if o.startswith("trainer.max_epochs") else o
        for o in data["train_overrides"]
    ]
    (root / "experiment.yaml").write_text(yaml.safe_dump(data, sort_keys=False))

    def git(*args):
        return subprocess.run(
            ["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t", *args],
            capture_output=True, text=True, check=True,
        ).stdout.strip()  # fmt: skip

    git("init", "-q")
    git("add", ".")
    git("commit", "-qm", "the experiment")
    commit = git("rev-parse", "HEAD")
    done = subprocess.run(
        ["ray", "job", "submit", "--address", address, "--working-dir", str(REPO), "--",
         "python", "jobs/experiment.py", "--config", "experiment.yaml", "--root", str(root)],
        env=env, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    said = done.stdout + done.stderr
    assert done.returncode == 0 and "succeeded" in said, said[-3000:]
    manifest = json.loads((root / "data/experiments/tiny/tsptw8/train/manifest.json").read_text())
    assert {entry["commit"] for entry in manifest["shards"]} == {commit}
    run = json.loads((root / "runs/experiments/tiny/tsptw8/ec_ce/run.json").read_text())
    assert run["commit"] == commit and run["epochs"] == 1
    assert (root / "runs/experiments/tiny/table1/tsptw8/table1.md").is_file()
    assert (root / "runs/experiments/tiny/models/tsptw8/ec_ce/model.json").is_file()
