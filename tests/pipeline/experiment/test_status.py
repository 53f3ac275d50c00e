"""An experiment's status from its files: steps in flight, a dataset's pace, the one line."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from pipeline.dataset.progress import dataset_eta
from pipeline.experiment.spec import load_experiment
from pipeline.experiment.status import experiment_status, status_line, write_driver
from tests.pipeline.experiment.test_runner import tiny_config


def _shards(directory, times):
    """Empty shard files whose modification times are ``times``."""
    directory.mkdir(parents=True, exist_ok=True)
    for index, when in enumerate(times):
        path = directory / f"shard-{index:06d}.tar"
        path.write_bytes(b"")
        os.utime(path, (when, when))


def test_a_dataset_in_flight_is_running_and_its_table_of_the_same_name_waits(tmp_path):
    """The driver's in-flight dataset shows as running; the table named as it does not."""
    plan = load_experiment(tiny_config(tmp_path))
    write_driver(plan, [plan.datasets[0].key])  # this process is the driver: alive
    status = experiment_status(plan)
    assert status["datasets"]["tsptw8"]["state"] == "running"
    assert status["tables"]["tsptw8"]["state"] == "waiting"


def test_a_dataset_another_job_is_making_is_running_by_that_job(tmp_path):
    """A dataset whose lock another process holds is running, by that pid, in the status and
    its line; it is waiting again once that job lets go."""
    import subprocess
    import sys

    plan = load_experiment(tiny_config(tmp_path))
    output = plan.datasets[0].config.output
    hold = (
        "import sys\nfrom pipeline.dataset.make import output_lock\n"
        f"with output_lock({str(output)!r}):\n"
        "    print('held', flush=True)\n    sys.stdin.readline()\n"
    )
    holder = subprocess.Popen(
        [sys.executable, "-c", hold], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        entry = experiment_status(plan)["datasets"]["tsptw8"]
        line = status_line(experiment_status(plan))
    finally:
        holder.communicate("\n", timeout=60)
    assert entry["state"] == "running" and entry["by"] == f"another job (pid {holder.pid})"
    assert f"tsptw8 0/{entry['of']} shards (by another job (pid {holder.pid}))" in line
    assert experiment_status(plan)["datasets"]["tsptw8"]["state"] == "waiting"


def test_a_step_on_a_made_dataset_waits_for_a_cpu_and_one_on_a_failed_dataset_says_so():
    """A made dataset is no reason to wait; a failed or refused one is named as such."""
    from pipeline.experiment.status import _dataset_reason

    assert _dataset_reason("d", {"state": "done", "shards": 7, "of": 7}) is None
    failed = {"state": "failed", "shards": 3, "of": 7, "reason": "audit 97.6 %"}
    assert _dataset_reason("d", failed) == "its dataset d failed"
    assert _dataset_reason("d", {"state": "refused", "reason": "x"}) == "its dataset d refused"
    running = {"state": "running", "shards": 3, "of": 7}
    assert _dataset_reason("d", running) == "waiting for its dataset d (running, 3 of 7 shards)"


def test_a_datasets_pace_comes_from_the_shards_of_the_last_half_hour(tmp_path):
    """Shards every 60 s in the window give 60 per hour; older ones do not count."""
    now = 1_000_000.0
    _shards(tmp_path / "train", [now - 7200, now - 5000, now - 240, now - 180, now - 120])
    _shards(tmp_path / "val", [now - 60])  # every split counts
    eta = dataset_eta(tmp_path, left=30, now=now)
    assert eta == {"shards_per_hour": 60.0, "eta_seconds": 1800}


def test_a_datasets_pace_counts_only_the_shards_of_its_current_driver(tmp_path):
    """Shards from before a restart do not stretch the pace over the hours nothing ran."""
    now = 1_000_000.0
    started = now - 600  # the driver restarted ten minutes ago, after a stop of hours
    _shards(tmp_path / "train", [now - 1700, now - 1650, now - 180, now - 120, now - 60])
    assert dataset_eta(tmp_path, left=30, now=now, since=started) == {
        "shards_per_hour": 60.0,
        "eta_seconds": 1800,
    }
    assert dataset_eta(tmp_path, left=30, now=now)["shards_per_hour"] < 10  # what it was


def test_the_status_reads_the_pace_since_the_drivers_start(tmp_path):
    """The status passes the driver's start: old shards of the running dataset do not count."""
    plan = load_experiment(tiny_config(tmp_path))
    step = plan.datasets[0]
    now = time.time()
    write_driver(plan, [step.key], started=now - 600)
    _shards(
        Path(step.config.output) / "train", [now - 1700, now - 1650, now - 180, now - 120, now - 60]
    )
    status = experiment_status(plan)["datasets"][step.name]
    assert status["state"] == "running" and status["shards_per_hour"] == 60.0


def _training_files(run_dir, epochs, progress):
    """A training's history.json with ``epochs`` rows and its progress.json."""
    import json

    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "run_state.json").write_text("{}")
    rows = [{"epoch": e, "seconds": 600.0, "val_macro_f1": 0.9} for e in range(1, epochs + 1)]
    (run_dir / "history.json").write_text(json.dumps({"max_epochs": 30, "epochs": rows}))
    (run_dir / "progress.json").write_text(json.dumps(progress))


def test_a_running_training_says_how_far_its_epoch_is(tmp_path):
    """Inside epoch 5 at 41 %: the status gives the per cent and the time its rest takes."""
    plan = load_experiment(tiny_config(tmp_path))
    step = plan.trainings[0]
    progress = {"epoch": 5, "max_epochs": 30, "batches": 41, "of": 100, "seconds_per_batch": 6.0}
    _training_files(step.run_dir, 4, progress)
    write_driver(plan, [step.key])
    status = experiment_status(plan)
    entry = status["trainings"][step.key]
    assert entry["state"] == "running" and entry["epoch"] == 4
    assert entry["in_epoch"] == {"epoch": 5, "max_epochs": 30, "done_pct": 41.0, "eta_seconds": 354}
    assert (
        f"{step.key} epoch 4/30 val macro-F1 90.0 % ETA <= 4.3 h, epoch 5 at 41 % (6 min left)"
        in (status_line(status))
    )


def test_a_first_epoch_in_progress_shows_before_any_epoch_ends(tmp_path):
    """No epoch finished yet: the line still says where the first one is."""
    plan = load_experiment(tiny_config(tmp_path))
    step = plan.trainings[0]
    progress = {"epoch": 1, "max_epochs": 30, "batches": 10, "of": 40, "seconds_per_batch": None}
    _training_files(step.run_dir, 0, progress)
    write_driver(plan, [step.key])
    status = experiment_status(plan)
    assert status["trainings"][step.key]["in_epoch"]["done_pct"] == 25.0
    assert f"{step.key} epoch 1 at 25 %" in status_line(status)


def test_a_finished_epochs_progress_file_is_not_shown_as_running(tmp_path):
    """A progress.json of an epoch already in the history adds nothing."""
    plan = load_experiment(tiny_config(tmp_path))
    step = plan.trainings[0]
    progress = {"epoch": 4, "max_epochs": 30, "batches": 100, "of": 100, "seconds_per_batch": 6.0}
    _training_files(step.run_dir, 4, progress)
    assert "in_epoch" not in experiment_status(plan)["trainings"][step.key]


@pytest.mark.parametrize(
    "progress", [{"epoch": 5, "batches": "x", "of": 9}, {"epoch": "?", "of": 3}, [1]]
)
def test_a_progress_file_it_cannot_read_leaves_the_status_standing(tmp_path, progress):
    """A hand-edited progress.json is left out of the status, not a crash of it."""
    plan = load_experiment(tiny_config(tmp_path))
    step = plan.trainings[0]
    _training_files(step.run_dir, 4, progress)
    entry = experiment_status(plan)["trainings"][step.key]
    assert entry["epoch"] == 4 and "in_epoch" not in entry


def test_too_few_recent_shards_give_no_pace(tmp_path):
    """Two shards in the window (or none) are no pace: no ETA rather than a wild one."""
    now = 1_000_000.0
    _shards(tmp_path / "train", [now - 9000, now - 100, now - 50])
    assert dataset_eta(tmp_path, left=10, now=now) is None
    assert dataset_eta(tmp_path / "absent", left=10, now=now) is None


def test_the_status_line_names_a_running_dataset_with_its_shards_and_eta():
    """The minute line says which dataset is being made, how far, and when it ends."""
    status = {
        "experiment": "x",
        "counts": {"running": 1, "waiting": 2},
        "datasets": {
            "a": {"state": "running", "shards": 451, "of": 1580, "eta_seconds": 37800},
            "b": {"state": "waiting", "shards": 0, "of": 10},
        },
        "trainings": {},
    }
    line = status_line(status)
    assert line == "experiment x: 1 running, 2 waiting | a 451/1580 shards ETA 10.5 h"


def test_the_status_command_reads_an_experiment_without_importing_torch(tmp_path):
    """Planning and reporting an experiment import neither torch nor Lightning (seconds each)."""
    import subprocess
    import sys

    config = tiny_config(tmp_path)
    probe = (
        "import sys\n"
        "from pipeline.experiment.spec import load_experiment\n"
        "from pipeline.experiment.status import experiment_status\n"
        "import pipeline.table1.table\n"
        f"experiment_status(load_experiment({str(config)!r}))\n"
        "print(sorted(m for m in ('torch', 'lightning') if m in sys.modules))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120
    )
    assert done.stdout.strip() == "[]", done.stdout + done.stderr


def test_the_soonest_early_stop_counts_the_epochs_since_the_last_real_improvement():
    """Patience 3, min_delta 0.001: epochs 3 (+0.0005) and 4 do not improve, one epoch is left."""
    from pipeline.experiment.status import epochs_before_early_stop

    assert epochs_before_early_stop([0.5, 0.6, 0.6005], 3, 0.001) == 2
    assert epochs_before_early_stop([0.5, 0.6, 0.6005, 0.59], 3, 0.001) == 1
    assert epochs_before_early_stop([0.5, 0.6, 0.6005, 0.59, 0.62], 3, 0.001) == 3
    assert epochs_before_early_stop([0.5, None], 3, 0.001) is None


def test_the_replayed_early_stop_rule_is_lightnings():
    """On random curves the replay stops at the epoch Lightning's EarlyStopping stops at."""
    import numpy as np
    import torch
    from lightning.pytorch.callbacks import EarlyStopping

    from pipeline.experiment.status import epochs_before_early_stop

    rng = np.random.default_rng(7)
    for _ in range(200):
        patience, min_delta = int(rng.integers(1, 5)), float(rng.choice([0.0, 0.001, 0.01]))
        scores = list(np.round(0.8 + np.cumsum(rng.normal(0.001, 0.004, 30)), 4))
        rule = EarlyStopping(monitor="val_macro_f1", mode="max", patience=patience,
                             min_delta=min_delta)  # fmt: skip
        stopped_at = next(
            (i + 1 for i, s in enumerate(scores)
             if rule._evaluate_stopping_criteria(torch.tensor(s, dtype=torch.float64))[0]),
            None,
        )  # fmt: skip
        if stopped_at is None:
            continue
        # one epoch before Lightning stops, the replay says exactly one epoch is left
        assert epochs_before_early_stop(scores[: stopped_at - 1], patience, min_delta) == 1
        assert epochs_before_early_stop(scores[:stopped_at], patience, min_delta) == 0


def test_the_status_line_gives_a_trainings_soonest_and_latest_end():
    """With early stopping the line says when the run can end at the soonest and at the latest."""
    status = {
        "experiment": "x",
        "counts": {"running": 1},
        "datasets": {},
        "trainings": {
            "t/ec_ce": {"state": "running", "epoch": 18, "max_epochs": 100,
                        "val_macro_f1": 0.9255, "eta_seconds": 33162, "eta_min_seconds": 1618}
        },
    }  # fmt: skip
    line = status_line(status)
    assert (
        line
        == "experiment x: 1 running | t/ec_ce epoch 18/100 val macro-F1 92.5 % ETA 27 min to 9.2 h"
    )
