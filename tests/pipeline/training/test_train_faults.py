"""Training under faults: killed runs resume to the same weights, SIGTERM says so, no server fails fast."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")

from mlflow.tracking import MlflowClient  # noqa: E402

from pipeline.dataset.provenance import code_commit  # noqa: E402
from pipeline.training.config import load_train_config  # noqa: E402
from pipeline.training.train import train  # noqa: E402
from rex.errors import RexError  # noqa: E402
from rex.model import load_classifier  # noqa: E402
from tests.pipeline.conftest import TINY_MODEL, default_sigint  # noqa: E402

pytestmark = [pytest.mark.training, pytest.mark.mlflow]

EPOCHS = 6
SLOW_STEPS = [*TINY_MODEL, "optim.batch_size=1", f"trainer.max_epochs={EPOCHS}"]


def command(data, out, uri):
    return [
        sys.executable,
        "jobs/train.py",
        "--data",
        str(data),
        "--model",
        "configs/model/ec_ce.yaml",
        *SLOW_STEPS,
        f"output={out}",
        f"tracking.uri={uri}",
    ]


def start_and_stop_after_first_epoch(args, sig, before=None) -> subprocess.CompletedProcess:
    """Run ``args``, send ``sig`` once the first epoch's checkpoint exists, wait for the end.

    ``before``: called just before the signal is sent.
    """
    out = Path(args[[a.startswith("output=") for a in args].index(True)].split("=", 1)[1])
    # Ctrl-C must reach the job even where this suite runs with SIGINT ignored (a shell's
    # background job): Python installs its KeyboardInterrupt handler only over the default
    proc = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_sigint,
    )
    checkpoint = out / "checkpoints" / "last.ckpt"
    # a bound, not a timing: on a starved machine the first checkpoint takes minutes
    deadline = time.monotonic() + 900
    while not checkpoint.exists() and time.monotonic() < deadline:
        if proc.poll() is not None:
            break
        time.sleep(0.01)
    assert proc.poll() is None, "training ended before it could be interrupted"
    if not checkpoint.exists():
        proc.kill()
        proc.communicate()
        pytest.fail("no checkpoint within 900 s: nothing to resume from")
    if before is not None:
        before()
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=240)
    return subprocess.CompletedProcess(args, proc.returncode, stdout, stderr)


@pytest.fixture(scope="module")
def uninterrupted(tiny_dataset, tmp_path_factory):
    """The weights of one uninterrupted SLOW_STEPS run, shared by every signal's case."""
    root = tmp_path_factory.mktemp("uninterrupted")
    whole = train(
        load_train_config(
            "configs/model/ec_ce.yaml",
            [*SLOW_STEPS, f"output={root}/whole", f"tracking.uri=sqlite:///{root}/mlflow.db"],
        ),
        tiny_dataset,
    )
    return load_classifier(whole.classifier).state_dict()


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT])
def test_an_interrupted_run_resumes_to_the_weights_of_an_uninterrupted_one(
    tiny_dataset, uninterrupted, tmp_path, sig
):
    """A run killed, stopped or interrupted resumes to the same weights as one never cut."""
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    args = command(tiny_dataset, tmp_path / "cut", uri)
    first = code_commit()  # the code the run starts with (read now: a commit may land meanwhile)
    stopped = start_and_stop_after_first_epoch(args, sig)
    if sig == signal.SIGKILL:
        assert stopped.returncode == -signal.SIGKILL
    else:
        code = 130 if sig == signal.SIGINT else 143
        assert stopped.returncode == code, stopped.stderr[-3000:]
        assert "rerun the same command to resume" in stopped.stderr
        assert "Traceback" not in stopped.stderr, stopped.stderr[-4000:]
    run_id = json.loads((tmp_path / "cut" / "run_state.json").read_text())["run_id"]
    assert not (tmp_path / "cut" / "run.json").exists()
    other = "f" * 40  # the resume runs other code: the record keeps both commits, in order
    resumed = subprocess.run(
        args, capture_output=True, text=True, timeout=600, env={**os.environ, "REX_COMMIT": other}
    )
    assert resumed.returncode == 0, resumed.stderr
    summary = json.loads(resumed.stdout)
    assert summary["run_id"] == run_id and summary["epochs"] == EPOCHS
    assert summary["commits"] == [first, other] and summary["commit"] == other
    assert MlflowClient(uri).get_run(run_id).info.status == "FINISHED"
    ours = load_classifier(tmp_path / "cut" / "classifier.pt").state_dict()
    assert all(torch.equal(ours[k], uninterrupted[k]) for k in ours)


@pytest.mark.slow
def test_a_run_killed_inside_an_epoch_resumes_there_to_the_weights_and_curve_of_an_unstopped_one(
    tiny_dataset, tmp_path
):
    """checkpoint_minutes: a SIGKILL between two epoch ends costs no epoch; same weights, same curve."""
    from pipeline.training.run_record import read_history

    uri, two = f"sqlite:///{tmp_path}/mlflow.db", "trainer.max_epochs=2"
    whole = train(
        load_train_config(
            "configs/model/ec_ce.yaml",
            [*SLOW_STEPS, two, f"output={tmp_path}/whole", f"tracking.uri={uri}"],
        ),
        tiny_dataset,
    )
    # a checkpoint after every batch; killed at the first one, inside the first epoch
    every_batch = "trainer.checkpoint_minutes=0.00001"
    args = [*command(tiny_dataset, tmp_path / "cut", uri), two, every_batch]
    stopped = start_and_stop_after_first_epoch(args, signal.SIGKILL)
    assert stopped.returncode == -signal.SIGKILL
    saved = torch.load(tmp_path / "cut" / "checkpoints" / "last.ckpt", weights_only=False)
    trained = saved["loops"]["fit_loop"]["epoch_loop.batch_progress"]["current"]["processed"]
    assert 0 < trained < 24  # inside an epoch of 24 batches of one route
    assert len(saved["rex_running_train"]["lengths"]) == trained
    resumed = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert json.loads(resumed.stdout)["epochs"] == 2
    ours = load_classifier(tmp_path / "cut" / "classifier.pt").state_dict()
    theirs = load_classifier(whole.classifier).state_dict()
    assert all(torch.equal(ours[k], theirs[k]) for k in ours)
    curve = [
        {k: v for k, v in row.items() if k != "seconds"}
        for row in read_history(tmp_path / "cut")["epochs"]
    ]
    assert curve == [
        {k: v for k, v in row.items() if k != "seconds"}
        for row in read_history(tmp_path / "whole")["epochs"]
    ]


def test_ctrl_c_that_finds_the_tracking_store_locked_still_stops_cleanly(tiny_dataset, tmp_path):
    """Lightning's "mark the run failed" meets a locked store (as after a Ctrl-C inside an
    MLflow write): exit 130 and the resume hint all the same, and the rerun resumes."""
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    args = command(tiny_dataset, tmp_path / "cut", uri)
    lock = sqlite3.connect(tmp_path / "mlflow.db", isolation_level=None)
    try:
        stopped = start_and_stop_after_first_epoch(
            args, signal.SIGINT, before=lambda: lock.execute("BEGIN IMMEDIATE")
        )
    finally:
        lock.close()
    assert "database is locked" in stopped.stderr, stopped.stderr[-3000:]  # locked when marked
    assert stopped.returncode == 130, stopped.stderr[-3000:]
    assert "rerun the same command to resume" in stopped.stderr
    assert "Traceback" not in stopped.stderr  # MLflow's logged lock error is one line of ours
    run_id = json.loads((tmp_path / "cut" / "run_state.json").read_text())["run_id"]
    resumed = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["run_id"] == run_id


def test_sigterm_inside_an_epoch_lets_the_tracking_write_under_way_finish_then_stops(
    tiny_dataset, tmp_path, monkeypatch
):
    """SIGTERM that lands just before an MLflow write mid-epoch stops training at the batch
    end, after the write (not inside it): 143, the write in the store, the rerun resumes."""
    # (raised at once, the stop would land between the signal and the write: no metric)
    from lightning.pytorch.callbacks import Callback

    import pipeline.training.train as training
    from rex.stopping import EXIT_SIGTERM, sigterm_raises

    class SigtermThenWrite(Callback):
        sent = False

        def on_train_batch_end(self, trainer, module, outputs, batch, batch_idx):
            if trainer.current_epoch == 1 and batch_idx == 1 and not self.sent:  # a checkpoint
                self.sent = True
                os.kill(os.getpid(), signal.SIGTERM)
                trainer.logger.log_metrics({"written_after_sigterm": 1.0}, step=0)

    made = training._callbacks
    monkeypatch.setattr(training, "_callbacks", lambda *a: [*made(*a), SigtermThenWrite()])
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    config = load_train_config(
        None, [*TINY_MODEL, "trainer.max_epochs=3", f"output={tmp_path}/cut", f"tracking.uri={uri}"]
    )
    with sigterm_raises(), pytest.raises(training.TrainingInterrupted) as stopped:
        train(config, tiny_dataset)
    assert stopped.value.exit_code == EXIT_SIGTERM and "rerun the same command" in str(
        stopped.value
    )
    run_id = json.loads((tmp_path / "cut" / "run_state.json").read_text())["run_id"]
    written = MlflowClient(uri).get_metric_history(run_id, "written_after_sigterm")
    assert [m.value for m in written] == [1.0]
    monkeypatch.setattr(training, "_callbacks", made)
    assert train(config, tiny_dataset).run_id == run_id


def test_an_unreachable_tracking_server_fails_fast_naming_it(tiny_dataset, tmp_path):
    """An MLflow server that does not answer fails the run at once, naming it."""
    config = load_train_config(
        None, [*TINY_MODEL, f"output={tmp_path}/run", "tracking.uri=http://127.0.0.1:9"]
    )
    started = time.monotonic()
    with pytest.raises(RexError, match=r"http://127\.0\.0\.1:9 does not answer"):
        train(config, tiny_dataset)
    assert time.monotonic() - started < 30


def test_an_unfinished_run_of_another_config_is_not_resumed(tiny_dataset, tmp_path):
    """An unfinished run of another config in the output is not resumed, and says so."""
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    args = command(tiny_dataset, tmp_path / "cut", uri)
    start_and_stop_after_first_epoch(args, signal.SIGKILL)
    other = load_train_config(
        "configs/model/ec_ce.yaml",
        [*SLOW_STEPS, "optim.lr=0.01", f"output={tmp_path}/cut", f"tracking.uri={uri}"],
    )
    with pytest.raises(RexError, match="unfinished run of another config"):
        train(other, tiny_dataset)


def test_a_resumed_run_may_change_its_stopping_rule_and_threads(tiny_dataset, tmp_path):
    """Stopping rule, threads and lr schedule are not the run's identity: it resumes, tagged."""
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    args = command(tiny_dataset, tmp_path / "cut", uri)
    start_and_stop_after_first_epoch(args, signal.SIGKILL)
    first_run = json.loads((tmp_path / "cut" / "run_state.json").read_text())["run_id"]
    resumed = load_train_config(
        "configs/model/ec_ce.yaml",
        [
            *SLOW_STEPS,
            f"output={tmp_path}/cut",
            f"tracking.uri={uri}",
            "trainer.threads=1",
            "trainer.early_stop_patience=3",
            "optim.schedule=plateau",
        ],
    )
    result = train(resumed, tiny_dataset)
    assert result.run_id == first_run
    tags = MlflowClient(uri).get_run(first_run).data.tags
    assert tags["optim.schedule from epoch 2"].startswith("schedule=plateau")
    # the epoch before the kill is counted too: its time came back with the checkpoint
    clock = torch.load(result.best_checkpoint.replace("best", "last"), weights_only=False)
    assert len(clock["callbacks"]["EpochClock"]["seconds"]) == result.epochs


@pytest.mark.slow
def test_sigterm_after_the_epochs_is_one_line_and_143(tiny_dataset, tmp_path):
    """SIGTERM during the final test, files or registration (after the classifier is written,
    before run.json): one line, exit 143, no traceback, and the rerun finishes the run."""
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    out = tmp_path / "final"
    args = command(tiny_dataset, out, uri)
    args = [a for a in args if not a.startswith("trainer.max_epochs=")] + ["trainer.max_epochs=1"]
    proc = subprocess.Popen(
        args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint
    )
    deadline = time.monotonic() + 240
    while not (out / "classifier.pt").exists() and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        time.sleep(0.005)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=240)
    if (out / "run.json").exists():
        pytest.skip("the run finished before the signal arrived")
    assert proc.returncode == 143, stderr[-3000:]
    assert "stopped by SIGTERM after training" in stderr and "Traceback" not in stderr
    resumed = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert json.loads(resumed.stdout)["test_macro_f1"] >= 0
