"""Tests for pipeline.operations.tracking: where runs go and how a new store is made."""

from __future__ import annotations

import multiprocessing

import pytest

from pipeline.operations.tracking import prepare_store

pytestmark = pytest.mark.mlflow

_JOBS = 4


def _prepare(uri: str, start, results) -> None:
    """A job's first touch of the store, released together with the others'."""
    import mlflow.tracking  # noqa: F401  (imported before the barrier: only the store races)

    start.wait()
    try:
        results.put(("ok", prepare_store(uri, "rex")))
    except Exception as exc:  # the race's error is what the test reports
        results.put(("error", f"{type(exc).__name__}: {exc}".splitlines()[0]))


def test_jobs_starting_together_on_a_new_store_all_get_one_experiment(tmp_path):
    """Four processes creating one new SQLite store at once: no error, one experiment id."""
    uri = f"sqlite:///{tmp_path / 'mlruns' / 'mlflow.db'}"
    context = multiprocessing.get_context("spawn")
    start, results = context.Barrier(_JOBS), context.Queue()
    jobs = [context.Process(target=_prepare, args=(uri, start, results)) for _ in range(_JOBS)]
    for job in jobs:
        job.start()
    outcomes = [results.get(timeout=120) for _ in jobs]
    for job in jobs:
        job.join(timeout=30)
    assert [kind for kind, _ in outcomes] == ["ok"] * _JOBS, outcomes
    assert len({value for _, value in outcomes}) == 1


def test_a_prepared_store_keeps_its_experiment(tmp_path):
    """Preparing an existing store again returns the same id and adds no experiment."""
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    first = prepare_store(uri, "rex")
    assert prepare_store(uri, "rex") == first
    names = [e.name for e in MlflowClient(uri).search_experiments()]
    assert names.count("rex") == 1


def test_a_macro_f1_history_reads_per_cent_and_older_stores_shares(tmp_path):
    """Per-cent metrics and a store's older share metrics give the same curve; a re-logged epoch counts once."""
    from mlflow.tracking import MlflowClient

    from pipeline.operations.tracking import macro_f1_history

    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = client.create_experiment("curves")
    now, older = client.create_run(experiment), client.create_run(experiment)
    for step, value in ((0, 50.0), (1, 60.0), (1, 70.0)):  # epoch 2 logged again on resume
        client.log_metric(now.info.run_id, "val_macro_f1_pct", value, step=step)
        client.log_metric(older.info.run_id, "val_macro_f1", value / 100, step=step)
    expected = [(1, pytest.approx(0.5)), (2, pytest.approx(0.7))]
    assert macro_f1_history(client, now.info.run_id, "val") == expected
    assert macro_f1_history(client, older.info.run_id, "val") == expected
    assert macro_f1_history(client, now.info.run_id, "train") == []
