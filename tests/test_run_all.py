"""The quickstart chain (jobs/run_all.py): a stop during training says so and exits as signalled."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("torch")

from tests.pipeline.conftest import default_sigint

pytestmark = [pytest.mark.training, pytest.mark.mlflow]


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_stop_during_training_exits_with_the_signal_code_and_the_resume_hint(tmp_path, sig, code):
    """SIGTERM / Ctrl-C in the training step give 143 / 130 and "rerun", not exit 2 "error"."""
    out = tmp_path / "quick"
    args = [
        sys.executable,
        "jobs/run_all.py",
        "--no-ray",
        "--train",
        "20",
        "--epochs",
        "400",  # far more than the test waits for: the stop lands mid-training
        "--out",
        str(out),
        "--tracking",
        f"sqlite:///{tmp_path}/mlflow.db",
    ]
    proc = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint
    )
    checkpoint = out / "ec_scbce" / "checkpoints" / "last.ckpt"
    deadline = time.monotonic() + 300
    while not checkpoint.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the chain ended before its training could be stopped"
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=240)
    assert proc.returncode == code, stderr[-2000:]
    assert "run_all: error" not in stderr
    assert "rerun the same command" in stderr
    assert "Traceback" not in stderr
