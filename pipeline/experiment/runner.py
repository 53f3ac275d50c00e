"""Run an experiment's plan on Ray: each dataset, its trainings side by side, its tables.

:func:`run_experiment` makes every dataset that is missing or incomplete (the
dataset job's own driver, resumed), in the order declared, and as soon as one is
complete submits its unfinished trainings as Ray tasks with the CPUs and GPUs
their variants declare, while the next dataset is made (Ray runs as many side by
side as the cluster has room for, never more; a dataset's workers wait for CPUs
the trainings hold). A dataset that fails (its audit, a shard on every attempt)
fails its tables and their trainings; the rest go on. It writes each table once all of
its trainings are done (its evaluation as a Ray task when something is left to
score; from the records alone when not), ships a model and scores a size row once
its training is done, each as soon as it can: while a later dataset is still being
made (the dataset job calls back into the driver as it runs). A step whose result
exists is skipped,
so rerunning the same command after a kill, a reboot or the next day continues:
shards are made once, trainings go on from their last checkpoint (a killed Ray
worker is retried by Ray and resumes the same way), tables are rewritten.

Every minute (and at each step's end) it prints one line of what is done,
running (epoch, validation macro-F1, ETA) and waiting; :func:`experiment_status`
says the same as a dict, from the files alone, for ``jobs/experiment.py --status``.
All trainings and evaluations are children of one MLflow parent run per
experiment (its id is kept in the experiment's run directory, so a resumed
experiment keeps its parent).
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from pathlib import Path

from omegaconf import OmegaConf

from pipeline.dataset.config import ConfigError
from pipeline.dataset.provenance import code_commit
from pipeline.dataset.samples import missing_shards
from pipeline.experiment.sizes import score_row, write_sizes
from pipeline.experiment.spec import Plan, ShipStep, TableStep, TrainingStep
from pipeline.experiment.status import (
    experiment_dir,
    experiment_status,
    needed_datasets,
    status_line,
    write_driver,
)
from pipeline.ray_workdir import in_directory
from pipeline.training.config import TrainConfig
from rex.atomic import write_atomic

PROGRESS_SECONDS = 60.0
#: seconds between tries for a dataset another job (another experiment) is writing
DATASET_WAIT_SECONDS = 10.0
#: Ray retries a training or evaluation task whose worker died this often (each retry
#: resumes the training from its last checkpoint)
TASK_RETRIES = 3


# --------------------------------------------------------------------------- tasks


def _train_task(config: dict, data: str) -> str:
    """Ray task: train one variant (resuming its run directory), its log in ``train.log``."""
    from pipeline.training.train import train

    train_config: TrainConfig = OmegaConf.to_object(
        OmegaConf.merge(OmegaConf.structured(TrainConfig), config)
    )
    run_dir = Path(train_config.output)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "worker.pid").write_text(f"{os.getpid()}\n")
    with open(run_dir / "train.log", "a") as log, contextlib.redirect_stdout(log):
        with contextlib.redirect_stderr(log):
            train(train_config, data)
    return str(run_dir)


def _table_task(table: TableStep, run_dirs: list[str], tracking, experiment, parent) -> str:
    """Ray task (or in-process call): score what the table lacks and write it."""
    from pipeline.table1.table import build_table

    entry, data = table.entry, table.dataset.config
    out = Path(entry.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "evaluation.log", "a") as log:
        build_table(
            data.problem,
            data.customers,
            data.output,
            run_dirs,
            out,
            annotators=entry.baselines,
            reuse_annotators=entry.reuse_annotators,
            reuse_classifiers=True,
            baseline_limit=entry.baseline_limit,
            limit=entry.limit,
            tracking=tracking,
            experiment=experiment,
            parent_run_id=parent,
            cvrp_kept=data.cvrp_kept,
            pctsptw_compared=data.pctsptw_compared,
            progress=log,
        )
    return str(out / "table1.md")


def _ship_task(step: ShipStep) -> str:
    """Ray task: ship the training's classifier into its models folder."""
    from pipeline.operations.shipping import ship

    ship(step.run_dir(), step.dataset.config, step.out, name=step.training.key)
    return str(step.out)


# --------------------------------------------------------------------------- driver


def check_resources(plan: Plan) -> None:
    """Refuse a step that asks for more CPUs or GPUs than the (started) cluster has."""
    import ray

    have = ray.cluster_resources()
    cpus, gpus = have.get("CPU", 0.0), have.get("GPU", 0.0)
    for step in plan.trainings:
        if step.cpus > cpus or step.gpus > gpus:
            raise ConfigError(
                f"variant {step.variant} asks for {step.cpus:g} CPU(s) and {step.gpus:g} GPU(s); "
                f"the cluster has {cpus:g} CPU(s) and {gpus:g} GPU(s)"
            )


def parent_run(plan: Plan) -> str | None:
    """The experiment's MLflow parent run (created once, its id kept in the experiment dir)."""
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    from pipeline.operations.tracking import prepare_store, tracking_uri

    tracking = plan.config.tracking
    if tracking.uri == "off":
        return None
    path = experiment_dir(plan) / "parent_run.json"
    uri = tracking_uri(tracking.uri)
    experiment_id = prepare_store(uri, tracking.experiment)
    client = MlflowClient(uri)
    if path.exists():
        kept = json.loads(path.read_text())["run_id"]
        try:
            client.get_run(kept)
            return kept
        except MlflowException:
            # the store that held it was removed or is another one: children need a parent
            # that exists, so this store gets a new one
            print(
                f"experiment: parent run {kept} is not in {uri}; starting a new parent run",
                file=sys.stderr,
            )
    run = client.create_run(
        experiment_id,
        run_name=f"experiment {plan.config.name}",
        tags={"kind": "experiment", "experiment": plan.config.name},
    )
    write_atomic(path, json.dumps({"run_id": run.info.run_id, "tracking_uri": uri}) + "\n")
    return run.info.run_id


def run_experiment(plan: Plan, *, progress=sys.stderr, progress_seconds=PROGRESS_SECONDS) -> dict:
    """Run every step of ``plan`` that is not done; the final :func:`experiment_status`.

    Raises
    ------
    ConfigError
        A step asks for more resources than the cluster has (before anything runs),
        or a dataset output holds another config or data version.
    RuntimeError
        A training or table failed after Ray's retries (the others still finished;
        the message names every failed step and its reason).
    """
    import ray

    from pipeline.dataset.make import start_ray

    needed = needed_datasets(plan)
    if needed:  # some step trains or scores; otherwise every table is rewritten from records
        start_ray()
        check_resources(plan)
    for step in plan.datasets:
        if step.name in needed:
            missing_shards(step.config)  # refuses another config or data version now
    parent = parent_run(plan) if needed else None
    say = _Reporter(plan, progress, progress_seconds)
    failed: dict[str, str] = {}
    pending: dict = {}  # object ref -> step key
    if needed:
        # every task runs in the driver's directory, where the plan's relative paths point,
        # and records the driver's commit (a Ray copy of the code has no .git to read it from)
        root = os.getcwd()
        task = {
            "max_retries": TASK_RETRIES,
            "runtime_env": {"env_vars": {"REX_COMMIT": code_commit()}},
        }
        train_remote = ray.remote(**task)(in_directory(root, _train_task))
        table_remote = ray.remote(**task, num_cpus=1)(in_directory(root, _table_task))
        # a size row or a model to ship scores at most 10K routes, a minute or two of one
        # thread: they take no CPU of their own, so they run at once beside a dataset job's
        # workers instead of waiting for its last shard
        size_remote = ray.remote(**task, num_cpus=0)(in_directory(root, score_row))
        ship_remote = ray.remote(**task, num_cpus=0)(in_directory(root, _ship_task))

    queued: list[TrainingStep] = []  # trainings whose dataset is complete, not submitted yet
    training_keys = {t.key for t in plan.trainings}
    dataset_of = {t.name: t.dataset.name for t in plan.tables}
    # datasets whose steps may run: made (or failed) in this run, or read by no unfinished step
    settled_data = {s.name for s in plan.datasets if s.name not in needed}
    tables_left, sizes_left, ships_left = list(plan.tables), list(plan.sizes), list(plan.ships)

    def release(limit: int | None) -> None:
        """Submit queued trainings while fewer than ``limit`` run (None: all of them)."""
        while queued:
            if limit is not None:
                refs = [r for r, key in pending.items() if key in training_keys]
                _, running = ray.wait(refs, num_returns=len(refs), timeout=0) if refs else ([], [])
                if len(running) >= limit:
                    return
            step = queued.pop(0)
            config = OmegaConf.to_container(OmegaConf.structured(step.config))
            config["tracking"]["parent_run_id"] = parent
            ref = train_remote.options(num_cpus=step.cpus, num_gpus=step.gpus).remote(
                config, step.data
            )
            pending[ref] = step.key
            say.line(f"{step.key}: training submitted")

    def settled(training: TrainingStep) -> bool:
        """Whether the training is as it will stay in this run: its dataset was made (or
        failed) and it is neither queued nor running."""
        return (
            dataset_of[training.table] in settled_data
            and training.key not in pending.values()
            and training.key not in {q.key for q in queued}
        )

    def fail_dataset(step, reason: str) -> None:
        """Record a failed dataset and fail its unfinished trainings and its size rows."""
        failed[step.key] = reason
        say.line(f"{step.key}: FAILED: {reason}")
        for table in plan.tables:
            if table.dataset.name == step.name:
                for training in table.trainings:
                    if training.finished_dir() is None:
                        failed[training.key] = f"its dataset {step.name} failed"
        for size in plan.sizes:
            if size.dataset.name == step.name:
                failed[size.key] = f"its dataset {step.name} failed"

    def advance() -> None:
        """Submit every model to ship, size row and table whose inputs are settled (or write
        the table from its records), once each; the others wait for a later call."""
        for ship in list(ships_left):
            if not settled(ship.training):
                continue
            ships_left.remove(ship)
            if ship.training.key in failed:
                failed[ship.key] = f"its training {ship.training.key} failed"
            elif ship.run_dir() is None:
                say.line(
                    f"{ship.key}: not shipped: the record of {ship.training.key} keeps no "
                    f"weights (rerun with retrain=[{ship.training.key}] to train it again)"
                )
            elif not ship.is_current():
                pending[ship_remote.remote(ship)] = ship.key
        for size in list(sizes_left):
            if size.key in failed:
                sizes_left.remove(size)
                continue
            own = size.classifier.training
            if size.dataset.name not in settled_data or (own is not None and not settled(own)):
                continue  # its routes are not made yet, or its classifier still trains
            if size.key in pending.values():
                continue  # being scored (alone, while the classifier beside it trains)
            beside = size.beside.training if size.beside is not None else None
            last = beside is None or settled(beside)  # the row's last scoring in this run
            if own is not None and own.key in failed:
                failed[size.key] = f"its training {own.key} failed"
                last = True
            elif reason := size.waiting_reason():
                say.line(f"{size.key}: not scored: {reason}")
                last = True
            elif not size.is_current():  # scored alone now, again once the one beside is there
                pending[size_remote.remote(size, size.paths())] = size.key
            if last:
                sizes_left.remove(size)
        for table in list(tables_left):
            if table.dataset.name not in settled_data or not all(map(settled, table.trainings)):
                continue
            tables_left.remove(table)
            if table.dataset.key in failed:
                failed[table.key] = f"its dataset {table.dataset.name} failed"
                continue
            if {t.key for t in table.trainings} & set(failed):
                failed[table.key] = "a training of this table failed"
                continue
            run_dirs = [str(t.finished_dir()) for t in table.trainings]
            from pipeline.table1.table import evaluation_needed, write_table

            entry = table.entry
            if evaluation_needed(entry.out, run_dirs, entry.baselines, entry.reuse_annotators):
                ref = table_remote.remote(
                    table, run_dirs, tracking.uri, tracking.experiment, parent
                )
                pending[ref] = table.key
            else:  # every score is on record: the table is rewritten from them
                data = table.dataset.config
                write_table(
                    data.problem,
                    data.customers,
                    run_dirs,
                    entry.out,
                    reuse_annotators=entry.reuse_annotators,
                    cvrp_kept=data.cvrp_kept,
                    pctsptw_compared=data.pctsptw_compared,
                )
                say.line(f"table {table.name}: rewritten from its records -> {entry.out}")

    def collect(timeout: float) -> None:
        """Record the steps that finished (waiting up to ``timeout`` seconds for the first)."""
        if not pending:
            return
        done, _ = ray.wait(list(pending), num_returns=1, timeout=timeout)
        if done:  # and every other one finished by now
            done, _ = ray.wait(list(pending), num_returns=len(pending), timeout=0)
        for ref in done:
            key = pending.pop(ref)
            try:
                where = ray.get(ref)
                say.line(f"{key}: done -> {where}")
            except Exception as exc:  # a step's own error: recorded, the others go on
                failed[key] = _reason(exc)
                say.line(f"{key}: FAILED: {failed[key]}")
            if key.startswith("sizes/"):
                write_sizes_table()

    def write_sizes_table() -> None:
        sizes = plan.config.sizes
        where = write_sizes(list(plan.sizes), Path(sizes.out), sizes.readme)
        say.line(f"sizes: table -> {where}" + (f" and {sizes.readme}" if sizes.readme else ""))

    tracking = plan.config.tracking
    # each dataset's trainings start as soon as it is complete, while the next one is made
    # (Ray gives them CPUs as they free up; trainings_beside_datasets caps how many run beside
    # a dataset job). While a dataset is made, the driver keeps that cap as trainings finish,
    # and ships, scores and tables what is ready, so no result waits for the last dataset;
    # a failed dataset fails its tables, trainings and size rows
    beside = plan.config.trainings_beside_datasets
    flight: list[str] = []  # the dataset being made, then the steps in flight beside it

    def between() -> None:
        """Called by the dataset job as it runs: the other steps as they become ready."""
        collect(0)
        release(beside)
        advance()
        if [flight[0], *pending.values()] != flight:
            flight[1:] = pending.values()
            say.flight(list(flight))

    for step in plan.datasets:
        if step.name not in needed:
            continue  # every step that reads it is done: the shards need not be here
        flight[:] = [step.key, *pending.values()]
        between()  # what became ready since the last dataset
        reason = _make_dataset_step(step, say, progress, flight[1:], plan.config.cards, between)
        settled_data.add(step.name)
        if reason:
            fail_dataset(step, reason)
        else:
            tables = {t.name for t in plan.tables if t.dataset.name == step.name}
            queued += [t for t in plan.trainings if t.table in tables and t.finished_dir() is None]
    release(None)  # every dataset is made: the rest run as the cluster has room
    while True:
        advance()
        if not pending:
            break
        say.flight(list(pending.values()))
        collect(progress_seconds)
        say.tick()
    say.flight([])
    if plan.sizes:
        write_sizes_table()
    status = experiment_status(plan)
    say.line(status_line(status))
    if failed:
        raise RuntimeError(
            "; ".join(f"{key}: {reason}" for key, reason in failed.items())
            + " (the other steps are done; fix and rerun the same command to resume)"
        )
    return status


def _make_dataset_step(
    step, say: _Reporter, progress, training: list[str], cards: str | None, between=None
) -> str | None:
    """Make (or finish) one dataset and write its card; why it failed, or None.

    A dataset whose labels fail the audit (as soon as they cannot pass,
    :mod:`pipeline.dataset.audit_gate`, or when its last shard is in) fails, and so
    does every table on it; the experiment's other datasets and tables go on.
    ``training``: the trainings in flight meanwhile (the status shows them running).
    ``cards``: the folder the card is copied into (``<cards>/<name>``), failed or not: a
    failed dataset's card says why it failed.
    """
    from pipeline.dataset.audit_gate import AuditHopeless
    from pipeline.dataset.card import audit_failure
    from pipeline.dataset.make import ShardFailed, make_dataset

    try:
        if missing_shards(step.config):
            say.flight([step.key, *training])
            # another experiment making the same dataset: wait for it, then use (and finish)
            # what it made, instead of failing this one
            make_dataset(
                step.config,
                workers=step.workers,
                progress=progress,
                wait=DATASET_WAIT_SECONDS,
                between=between,
            )
    except (AuditHopeless, ShardFailed) as exc:
        _write_card(step, say, cards)
        return str(exc)
    _write_card(step, say, cards)
    return audit_failure(step.config)


def _write_card(step, say: _Reporter, cards: str | None) -> None:
    """Write the dataset's card beside its shards (unless current), and copy it to ``<cards>/<name>``."""
    from pipeline.dataset.card import card_is_current, publish_card, write_card

    if not card_is_current(step.config):
        write_card(step.config)
    if cards is not None:
        to = Path(cards) / step.name
        if publish_card(step.config, to):
            say.line(f"{step.key}: card copied to {to}")


def _reason(exc: BaseException) -> str:
    """The innermost message of a Ray task error (its cause's last line)."""
    cause = getattr(exc, "cause", None) or exc
    text = str(cause).strip().splitlines()
    return text[-1] if text else type(cause).__name__


class _Reporter:
    """Progress lines: one per finished step, and the status line every ``seconds``."""

    def __init__(self, plan: Plan, stream, seconds: float) -> None:
        self.plan, self.stream, self.seconds = plan, stream, seconds
        self.last = 0.0
        self.in_flight: list[str] = []
        self.started = time.time()  # the status's dataset pace counts this run's shards only

    def line(self, text: str) -> None:
        print(text, file=self.stream, flush=True)

    def flight(self, keys: list[str]) -> None:
        self.in_flight = keys
        write_driver(self.plan, keys, started=self.started)
        self.tick()

    def tick(self) -> None:
        now = time.monotonic()
        if now - self.last >= self.seconds:
            self.last = now
            self.line(status_line(experiment_status(self.plan)))
