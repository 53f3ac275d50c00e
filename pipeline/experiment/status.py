"""An experiment's state from its files: what is done, running and waiting, and why.

:func:`experiment_status` reads the shards, run directories, shipped models and size
records an experiment's steps leave, and the driver file the running driver keeps
(its pid and the steps in flight), so ``jobs/experiment.py --status`` answers
without Ray and while the driver runs. :func:`status_line` is the one line the
driver prints every minute.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from pipeline.dataset.config import ConfigError
from pipeline.dataset.make import lock_held_since, lock_holder
from pipeline.dataset.progress import dataset_eta
from pipeline.dataset.samples import missing_shards, shard_count
from pipeline.experiment.sizes import SizeStep
from pipeline.experiment.spec import Plan, ShipStep, TableStep, TrainingStep
from pipeline.training.run_record import read_history, read_progress
from rex.atomic import write_atomic
from rex.wall_time import wall_time

DRIVER = "driver.json"  # what the running driver last said: pid, in-flight steps, time


def experiment_dir(plan: Plan) -> Path:
    """``<runs>/<name>``: the experiment's trainings, its parent run id and driver state."""
    return Path(plan.config.runs) / plan.config.name


def training_state(step: TrainingStep) -> dict:
    """What one training has done: ``state`` (done / started / waiting), epoch, validation
    macro-F1 and, when started, an ETA from its mean epoch time: to max_epochs
    (``eta_seconds``) and, with early stopping, to the soonest epoch it can stop at
    (``eta_min_seconds``)."""
    finished = step.finished_dir()
    if finished is not None:
        run = json.loads((finished / "run.json").read_text())
        return {
            "state": "done",
            "epochs": run.get("epochs"),
            "val_macro_f1": run.get("val_macro_f1"),
            "record": str(finished),
        }
    history = read_history(step.run_dir)
    if not history or not history.get("epochs"):
        if not (step.run_dir / "run_state.json").exists():
            return {"state": "waiting"}
        state = {"state": "started"}
    else:
        rows = history["epochs"]
        seconds = [r["seconds"] for r in rows if r.get("seconds")]
        per_epoch = sum(seconds) / len(seconds) if seconds else None
        left = max(0, int(history.get("max_epochs", len(rows))) - len(rows))
        state = {
            "state": "started",
            "epoch": rows[-1]["epoch"],
            "max_epochs": history.get("max_epochs"),
            "val_macro_f1": rows[-1].get("val_macro_f1"),
            "eta_seconds": round(left * per_epoch) if per_epoch else None,
        }
        trainer = step.config.trainer
        if per_epoch and trainer.early_stop_patience is not None:
            scores = [r.get("val_macro_f1") for r in rows]
            soonest = epochs_before_early_stop(
                scores, trainer.early_stop_patience, trainer.early_stop_min_delta
            )
            if soonest is not None:
                state["eta_min_seconds"] = round(min(left, soonest) * per_epoch)
    if in_epoch := _in_epoch(step.run_dir, history):
        state["in_epoch"] = in_epoch
    return state


def epochs_before_early_stop(
    val_macro_f1: list[float | None], patience: int, min_delta: float
) -> int | None:
    """The fewest further epochs before early stopping can end a run whose validation
    macro-F1 per epoch so far is ``val_macro_f1``: none of them improving, the rule's count
    reaches ``patience``. Lightning's rule, replayed: an epoch improves when it beats the best
    so far by more than ``min_delta``. None when an epoch has no score on file."""
    best, waited = float("-inf"), 0
    for score in val_macro_f1:
        if score is None:
            return None
        if score - min_delta > best:
            best, waited = score, 0
        else:
            waited += 1
    return max(0, patience - waited)


def _in_epoch(run_dir: Path, history: dict | None) -> dict | None:
    """Where the epoch after the last finished one is (``progress.json``): its number, the
    per cent of its batches done and the seconds its rest takes at its pace; None when the
    run has no such epoch on file."""
    progress = read_progress(run_dir)
    finished = (history or {}).get("epochs") or []
    try:
        last = finished[-1]["epoch"] if finished else 0
        if not progress or not progress.get("of") or progress.get("epoch", 0) <= last:
            return None
        done, total = int(progress["batches"]), int(progress["of"])
        per_batch = progress.get("seconds_per_batch")
        return {
            "epoch": int(progress["epoch"]),
            "max_epochs": progress.get("max_epochs"),
            "done_pct": round(100 * done / total, 1),
            "eta_seconds": round(per_batch * max(0, total - done)) if per_batch else None,
        }
    except (KeyError, TypeError, ValueError, AttributeError):
        return None  # a file this code did not write: the status goes on without it


def experiment_status(plan: Plan) -> dict:
    """Every step's state, from the files (what ``jobs/experiment.py --status`` prints).

    A started training is ``running`` while the experiment's driver is alive and
    has it in flight, ``stopped`` otherwise (a rerun resumes it).
    """
    driver = _read_driver(plan)
    in_flight = set(driver.get("in_flight", [])) if driver.get("alive") else set()
    needed = needed_datasets(plan)
    datasets = {}
    ahead = None  # the first dataset still to make: the ones after it wait for it
    for step in plan.datasets:
        total = sum(shard_count(step.config, s) for s in ("train", "val", "test", "cf"))
        try:
            left = len(missing_shards(step.config))
        except ConfigError as exc:
            datasets[step.name] = {"state": "refused", "reason": str(exc)}
            continue
        state = "done" if left == 0 else ("running" if step.key in in_flight else "waiting")
        # another experiment (or a dataset job) that declares the same dataset may be making it
        other = lock_holder(step.config.output) if state == "waiting" else None
        if other == driver.get("pid"):
            other = None
        if other is not None:
            state = "running"
        elif state == "waiting" and step.name not in needed:
            state = "not needed"  # every step that reads it is done
        datasets[step.name] = {"state": state, "shards": total - left, "of": total}
        if other is not None:
            datasets[step.name]["by"] = f"another job (pid {other})"
        # another job's pace counts from when it took the dataset's lock, ours from our start
        since = driver.get("started") if other is None else lock_held_since(step.config.output)
        if state == "running" and (eta := dataset_eta(step.config.output, left, since=since)):
            datasets[step.name].update(eta)
        if state != "running" and (reason := _audit_verdict(step.config, left)):
            datasets[step.name].update(state="failed", reason=reason)
        state = datasets[step.name]["state"]
        if state == "waiting" and ahead is not None:  # the runner makes them one at a time
            datasets[step.name]["reason"] = f"waiting for {ahead} (one dataset at a time, in order)"
        if state in ("waiting", "running") and ahead is None:
            ahead = step.name
    dataset_of = {t.key: table.dataset.name for table in plan.tables for t in table.trainings}
    trainings = {}
    for step in plan.trainings:
        state = training_state(step)
        if state["state"] == "started":
            state["state"] = "running" if step.key in in_flight else "stopped"
        if state["state"] == "waiting" and step.key in dataset_of:
            name = dataset_of[step.key]
            state["reason"] = _dataset_reason(name, datasets[name]) or "waiting for a free CPU"
        trainings[step.key] = state
    tables = {}
    for table in plan.tables:
        done = (Path(table.entry.out) / "table1.md").exists() and all(
            trainings[t.key]["state"] == "done" for t in table.trainings
        )
        state = "done" if done else ("running" if table.key in in_flight else "waiting")
        tables[table.name] = {"state": state, "out": table.entry.out}
        if state == "waiting":
            tables[table.name]["reason"] = _table_reason(table, datasets, trainings)
    sizes = {step.name: size_state(step, in_flight) for step in plan.sizes}
    shipped = {step.training.key: ship_state(step, in_flight) for step in plan.ships}
    counts: dict[str, int] = {}
    for group in (datasets, trainings, tables, sizes, shipped):
        for entry in group.values():
            counts[entry["state"]] = counts.get(entry["state"], 0) + 1
    return {
        "experiment": plan.config.name,
        "driver": driver,
        "counts": counts,
        "datasets": datasets,
        "trainings": trainings,
        "tables": tables,
        "sizes": sizes,
        "shipped": shipped,
    }


def _dataset_reason(name: str, dataset: dict) -> str | None:
    """Why a step that reads dataset ``name`` cannot start yet, or None once it is made."""
    if dataset["state"] == "done":
        return None
    if dataset["state"] in ("failed", "refused"):  # it will not be made: its reason says why
        return f"its dataset {name} {dataset['state']}"
    shards = f"{dataset['shards']} of {dataset['of']} shards"
    return f"waiting for its dataset {name} ({dataset['state']}, {shards})"


def _table_reason(table: TableStep, datasets: dict, trainings: dict) -> str:
    """Why a table is not written yet: its trainings still to finish, or its dataset."""
    left = [t.variant for t in table.trainings if trainings[t.key]["state"] != "done"]
    if left:
        return f"waiting for {len(left)} of {len(table.trainings)} trainings ({', '.join(left)})"
    return _dataset_reason(table.dataset.name, datasets[table.dataset.name]) or "waiting its turn"


def ship_state(step: ShipStep, in_flight: set[str]) -> dict:
    """A model to ship: done (its folder holds the finished run's model), running, waiting."""
    if step.is_current():
        return {"state": "done", "out": str(step.out)}
    if step.key in in_flight:
        return {"state": "running"}
    if step.training.finished_dir() is None:
        return {"state": "waiting", "reason": f"waiting for the training {step.training.key}"}
    if step.run_dir() is None:
        return {
            "state": "waiting",
            "reason": f"its record keeps no weights (retrain to ship: retrain=[{step.training.key}])",
        }
    return {"state": "waiting"}


def size_state(step: SizeStep, in_flight: set[str]) -> dict:
    """A size row: done (scored with the current classifiers), running, or waiting (and why)."""
    if step.key in in_flight:
        return {"state": "running"}
    if step.is_current():
        if beside := step.beside_waiting():  # scored alone so far
            return {"state": "waiting", "reason": f"scored alone; beside it: {beside}"}
        return {"state": "done", "record": str(step.record_path)}
    reason = step.waiting_reason()
    return {"state": "waiting", **({"reason": reason} if reason else {})}


def _audit_verdict(config, left: int) -> str | None:
    """Why a dataset's labels fail its audit, from its shards: complete and below
    ``audit.min_agreement``, or unable to reach it any more (the audit gate); else None."""
    from pipeline.dataset.audit_gate import AuditGate
    from pipeline.dataset.card import audit_failure

    return audit_failure(config) if left == 0 else AuditGate.for_config(config).verdict()


def status_line(status: dict) -> str:
    """One line: counts by state, then every running training's epoch, F1 and ETA."""
    counts = ", ".join(f"{n} {state}" for state, n in sorted(status["counts"].items()))
    running = []
    for name, entry in status["datasets"].items():
        if entry["state"] == "running":
            eta = entry.get("eta_seconds")
            running.append(
                f"{name} {entry['shards']}/{entry['of']} shards"
                + (f" ETA {wall_time(eta)}" if eta is not None else "")
                + (f" (by {entry['by']})" if "by" in entry else "")
            )
    for key, entry in status["trainings"].items():
        if entry["state"] != "running" or not ("epoch" in entry or "in_epoch" in entry):
            continue
        parts = []
        if "epoch" in entry:
            f1 = entry.get("val_macro_f1")
            eta = entry.get("eta_seconds")
            soonest = entry.get("eta_min_seconds")
            if eta is None:
                until = ""
            elif soonest is not None and soonest < eta:  # early stopping may end it sooner
                until = f" ETA {wall_time(soonest)} to {wall_time(eta)}"
            else:
                until = f" ETA <= {wall_time(eta)}"
            parts.append(
                f"epoch {entry['epoch']}/{entry.get('max_epochs')}"
                + (f" val macro-F1 {100 * f1:.1f} %" if f1 is not None else "")
                + until
            )
        if now_epoch := entry.get("in_epoch"):
            eta = now_epoch.get("eta_seconds")
            parts.append(
                f"epoch {now_epoch['epoch']} at {now_epoch['done_pct']:.0f} %"
                + (f" ({wall_time(eta)} left)" if eta is not None else "")
            )
        running.append(f"{key} " + ", ".join(parts))
    return f"experiment {status['experiment']}: {counts}" + (
        " | " + "; ".join(running) if running else ""
    )


def _read_driver(plan: Plan) -> dict:
    path = experiment_dir(plan) / DRIVER
    try:
        driver = json.loads(path.read_text())
    except (OSError, ValueError):
        return {"alive": False}
    driver["alive"] = _pid_alive(driver.get("pid"))
    return driver


def _pid_alive(pid) -> bool:
    if not isinstance(pid, int):
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def write_driver(plan: Plan, in_flight: list[str], started: float | None = None) -> None:
    """Record this driver: its pid, the steps in flight, now and when it ``started``."""
    directory = experiment_dir(plan)
    directory.mkdir(parents=True, exist_ok=True)
    payload = {"pid": os.getpid(), "in_flight": sorted(in_flight), "time": time.time()}
    if started is not None:
        payload["started"] = started
    write_atomic(directory / DRIVER, json.dumps(payload) + "\n")


def needed_datasets(plan: Plan) -> set[str]:
    """Datasets some unfinished step reads: a training not done, or a table with scores to
    make. A table whose rows are all on record is rewritten without its dataset."""
    from pipeline.table1.table import evaluation_needed

    needed = set()
    for table in plan.tables:
        finished = [t.finished_dir() for t in table.trainings]
        entry = table.entry
        if None in finished or evaluation_needed(
            entry.out, [str(d) for d in finished], entry.baselines, entry.reuse_annotators
        ):
            needed.add(table.dataset.name)
    for ship in plan.ships:
        if not ship.is_current() and (ship.training.finished_dir() is None or ship.run_dir()):
            needed.add(ship.dataset.name)  # shipping scores the model on its test split
    for step in plan.sizes:
        # a classifier this run cannot provide (not shipped, a record without weights)
        # leaves the row waiting without making its dataset
        unavailable = any(
            r.path() is None and (r.training is None or r.training.finished_dir() is not None)
            for r in step.refs
        )
        if not unavailable and not step.is_current():
            needed.add(step.dataset.name)
    return needed


def status_json(plan: Plan) -> str:
    """:func:`experiment_status` as indented JSON."""
    return json.dumps(experiment_status(plan), indent=1)
