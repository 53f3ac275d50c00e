"""Train one classifier variant on a dataset, track it in MLflow, keep the best checkpoint.

What a run leaves in its output directory (``RUN_DIR``):

- ``checkpoints/best.ckpt``: the Lightning checkpoint with the best validation macro-F1;
- ``classifier.pt``: the same weights as a plain torch file (``rex.model.load_classifier``);
- ``config.yaml``: the resolved training config;
- ``run.json``: where the MLflow run is, the scores, throughput and memory;
- ``confusion_test.png``: the sequential confusion matrix on the test split (paper Fig. 6);
- ``test_metrics.json``: macro-F1, per-class F1, F1 per step and the per-step confusion counts;
- ``history.json``: every epoch's training and validation loss and macro-F1, learning rate and
  seconds (written after each epoch, so it shows a run's progress while it trains).
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import resource
import time
import warnings
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import lightning as L
from lightning.pytorch.callbacks import EarlyStopping, LearningRateMonitor, ModelCheckpoint
from lightning.pytorch.utilities.exceptions import SIGTERMException
from omegaconf import OmegaConf

from pipeline.dataset.provenance import code_commit
from pipeline.dataset.shards import MANIFEST, check_dataset, dataset_version
from pipeline.operations.registry import log_classifier_model
from pipeline.operations.tracking import (
    artifact_location,
    check_tracking,
    prepare_store,
    register_model,
    tracking_uri,
)
from pipeline.training.averaging import choose_average, top_checkpoints
from pipeline.training.config import SCHEDULE_KEYS, TrainConfig
from pipeline.training.data import RouteDataModule, dataset_problem
from pipeline.training.epoch_clock import EpochClock, hardware
from pipeline.training.epoch_history import EpochHistory
from pipeline.training.epoch_line import EpochLine
from pipeline.training.epoch_progress import EpochProgress
from pipeline.training.interval_checkpoint import IntervalCheckpoint
from pipeline.training.mlflow_logger import FailSafeMLFlowLogger
from pipeline.training.module import EdgeClassifierModule
from pipeline.training.run_record import HISTORY, TrainResult
from pipeline.training.sigterm_stop import StopAtBatchEnd
from rex.atomic import write_atomic
from rex.errors import RexError
from rex.figures import plot_sequential_confusion
from rex.model import save_classifier
from rex.stopping import (
    Interrupted,
    SigtermNote,
    Stopped,
    signal_behind,
    sigterm_noted,
    sigterm_raises,
)

RUN_STATE = "run_state.json"  # the MLflow run and config of a run in progress


def _write_json(path: Path, data: dict) -> None:
    write_atomic(path, json.dumps(data, indent=1))


class TrainingInterrupted(Interrupted, RexError):
    """Training was stopped by a signal; the run can be resumed by rerunning its command.

    ``exit_code``: what the job exits with, as a shell reports the signal (143
    SIGTERM, 130 Ctrl-C).
    """


@dataclass(frozen=True)
class ResumePoint:
    """Where an interrupted run stopped: its last checkpoint and MLflow run."""

    checkpoint: str
    run_id: str
    config: dict  # the config the run was last started with (fields added since: defaults)
    started_at: float | None = None  # time.time() of the run's first start (None: not kept)
    # the commits of the code that trained it so far, in order ("unrecorded": a start before
    # run_state.json kept them)
    commits: tuple[str, ...] = ()


def resume_point(run_dir: Path, config: TrainConfig) -> ResumePoint | None:
    """The unfinished run in ``run_dir`` to continue, if any (None: start a new run).

    Raises
    ------
    RexError
        When ``run_dir`` holds an unfinished run of another config (only when to stop
        and how many threads to use may change between the two: see :data:`RESUMABLE_CHANGES`).
    """
    last, state = run_dir / "checkpoints" / "last.ckpt", run_dir / RUN_STATE
    if (run_dir / "run.json").exists() or not last.exists() or not state.exists():
        return None
    saved = json.loads(state.read_text())
    ours = _comparable(OmegaConf.to_container(OmegaConf.structured(config)))
    # fields added since the run started take their defaults (an older run lacks them)
    theirs = OmegaConf.to_container(
        OmegaConf.merge(OmegaConf.structured(TrainConfig()), saved["config"])
    )
    if _comparable(theirs) != ours:
        raise RexError(
            f"{run_dir} holds an unfinished run of another config; rerun it with that config "
            "(see its config.yaml) or choose another output"
        )
    commits = tuple(saved.get("commits", ["unrecorded"]))
    return ResumePoint(str(last), saved["run_id"], theirs, saved.get("started_at"), commits)


# settings a resumed run may change: when to stop, the threads the machine has now, how often
# step losses are logged, and the learning-rate schedule from here on (a change is tagged on
# the MLflow run with its epoch)
RESUMABLE_CHANGES = {
    "trainer": (
        "max_epochs",
        "threads",
        "early_stop_patience",
        "early_stop_min_delta",
        "log_every_n_steps",
        "checkpoint_minutes",
    ),
    "optim": SCHEDULE_KEYS,
    "tracking": ("parent_run_id",),  # an experiment rerun makes a new parent run
}


def _comparable(config: dict) -> dict:
    config = json.loads(json.dumps(config))
    for section, keys in RESUMABLE_CHANGES.items():
        for key in keys:
            config[section].pop(key, None)
    return config


@dataclass(frozen=True)
class _Run:
    """What every step of one training needs to know about it."""

    config: TrainConfig
    data_dir: Path
    run_dir: Path
    uri: str
    problem: str
    customers: int
    started_at: float = 0.0
    commits: tuple[str, ...] = ()  # of the code that trained it so far, this start's last

    @property
    def last_checkpoint(self) -> Path:
        return self.run_dir / "checkpoints" / "last.ckpt"


def train(config: TrainConfig, data_dir: str | os.PathLike) -> TrainResult:
    """Train ``config``'s variant on ``data_dir`` (a dataset with train / val / test splits).

    Rerunning the same command on an interrupted run (SIGTERM, SIGKILL, a crash)
    continues it from its last checkpoint (``checkpoints/last.ckpt``, written at
    every epoch end) in the same MLflow run.
    """
    _quiet_third_party_notices()
    run = _prepare(config, data_dir)
    resume = resume_point(run.run_dir, config)
    (run.run_dir / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.structured(config)))
    module = _module(config, run.problem)
    data = _data_module(config, run.data_dir)
    logger = _logger(run, resume)
    _log_start(logger, module, run, resume)
    commits = resume.commits if resume else ()
    if not commits or commits[-1] != code_commit():  # a resume by other code: one more
        commits = (*commits, code_commit())
    run = replace(
        run,
        started_at=resume.started_at if resume and resume.started_at else time.time(),
        commits=commits,
    )
    _write_json(
        run.run_dir / RUN_STATE,
        {
            "run_id": logger.run_id,
            "config": OmegaConf.to_container(OmegaConf.structured(config)),
            "started_at": run.started_at,
            "commits": list(run.commits),
        },
    )
    best, clock, note = _checkpoint(run.run_dir), EpochClock(), SigtermNote()
    k = config.trainer.average_top_k
    top = top_checkpoints(run.run_dir, k) if k >= 2 else None
    callbacks = _callbacks(config, run.run_dir, best, clock) + ([top] if top else [])
    trainer = _trainer(config, logger, [*callbacks, StopAtBatchEnd(note)])
    fit_seconds = _fit(trainer, module, data, resume, run, note)
    # the test, the files and the registration: SIGTERM here is one line and 143 as well
    # (Lightning's own handler only covers the epochs)
    try:
        with sigterm_raises():
            return _finish(run, trainer, module, data, logger, (best, top), clock, fit_seconds)
    except (Stopped, Exception) as exc:
        # SIGTERM inside MLflow's or Lightning's code may come back as their own error
        if signal_behind(exc) is not Stopped:
            raise
        raise TrainingInterrupted(
            "stopped by SIGTERM after training, during the test or the registration; rerun "
            f"the same command to finish from the last checkpoint ({run.last_checkpoint})"
        ) from None


def _prepare(config: TrainConfig, data_dir: str | os.PathLike) -> _Run:
    """Check what the run needs before any work: hardware, tracking store, dataset; seed."""
    config.check_hardware()
    uri = tracking_uri(config.tracking.uri)
    check_tracking(uri)
    L.seed_everything(config.seed, workers=True, verbose=False)
    if config.trainer.threads is not None:
        import torch

        torch.set_num_threads(config.trainer.threads)
    data_dir = Path(data_dir)
    check_dataset(data_dir)  # train, val and test of one config, never a split copied in
    problem, customers = dataset_problem(data_dir / "train")
    run_dir = Path(config.output)
    run_dir.mkdir(parents=True, exist_ok=True)
    return _Run(config, data_dir, run_dir, uri, problem, customers)


def _module(config: TrainConfig, problem: str) -> EdgeClassifierModule:
    return EdgeClassifierModule(
        config.model_kwargs(problem),
        config.loss_kwargs(),
        lr=config.optim.lr,
        schedule=config.schedule_kwargs(),
        weight_decay=config.optim.weight_decay,
    )


def _data_module(config: TrainConfig, data_dir: Path) -> RouteDataModule:
    return RouteDataModule(
        str(data_dir),
        batch_size=config.optim.batch_size,
        num_workers=config.data.num_workers,
        cache=config.data.cache,
        join_vehicles=config.model.join_vehicles,
        seed=config.seed,
        train_limit=config.data.train_limit,
        val_limit=config.data.val_limit,
        test_limit=config.data.test_limit,
        augment=config.data.augment,
    )


def _logger(run: _Run, resume) -> FailSafeMLFlowLogger:
    """The run's MLflow logger: a new run, or the interrupted one being resumed."""
    config = run.config
    prepare_store(run.uri, config.tracking.experiment)  # another job may be creating it too
    logger = FailSafeMLFlowLogger(
        experiment_name=config.tracking.experiment,
        run_name=f"{config.name} {run.problem}{run.customers}",
        tracking_uri=run.uri,
        artifact_location=artifact_location(run.uri, config.tracking.experiment),
        tags={
            "problem": run.problem,
            "customers": str(run.customers),
            "variant": config.name,
            "data_version": str(dataset_version(run.data_dir)),
            **(
                {"mlflow.parentRunId": config.tracking.parent_run_id}
                if config.tracking.parent_run_id
                else {}
            ),
        },
        run_id=resume.run_id if resume else None,
    )
    # the UI's "model training" view, not its GenAI one
    logger.experiment.set_experiment_tag(
        logger.experiment_id, "mlflow.experimentKind", "custom_model_development"
    )
    return logger


def _log_start(logger, module: EdgeClassifierModule, run: _Run, resume) -> None:
    """Parameters of a new run (first: a run that crashes still says what it was), or the
    resume and any schedule change of a resumed one."""
    config, client, run_id = run.config, logger.experiment, logger.run_id
    if resume is None:
        logger.log_hyperparams(
            {
                **module.describe(),
                "batch_size": config.optim.batch_size,
                "max_epochs": config.trainer.max_epochs,
                "precision": config.trainer.precision,
                "data": str(run.data_dir),
                "train_limit": config.data.train_limit,
                "augment": config.data.augment,
                "seed": config.seed,
            }
        )
        _log_dataset_inputs(client, run_id, run.data_dir)
        return
    client.set_tag(run_id, "resumed_from", resume.checkpoint)
    before = {key: resume.config["optim"][key] for key in SCHEDULE_KEYS}
    now = config.schedule_kwargs()
    if before != now:
        import torch

        epoch = int(torch.load(resume.checkpoint, weights_only=False, map_location="cpu")["epoch"])
        # from epoch (1-based) epoch + 2 on; the earlier epochs ran with `before`
        client.set_tag(
            run_id,
            f"optim.schedule from epoch {epoch + 2}",
            ", ".join(f"{k}={v}" for k, v in now.items()),
        )


#: the MLflow input context of each split a training reads
SPLIT_CONTEXTS = {"train": "training", "val": "validation", "test": "test"}


def _log_dataset_inputs(client, run_id: str, data_dir: Path) -> None:
    """Log each split the training reads as an MLflow dataset input (the run's Datasets column).

    Its digest is that of the split's manifest, so two runs on the same shards show the same
    dataset and a run on a remade or extended split shows another.
    """
    from mlflow.data.dataset_source_registry import resolve_dataset_source
    from mlflow.data.meta_dataset import MetaDataset
    from mlflow.entities import DatasetInput, InputTag

    inputs = []
    for split, context in SPLIT_CONTEXTS.items():
        manifest = data_dir / split / MANIFEST
        if not manifest.exists():
            continue
        with warnings.catch_warnings():
            # MLflow registers its local source under two schemes ("" and "file") and warns
            # that a path matches both; either is the same class
            warnings.filterwarnings("ignore", message="The specified dataset source can be")
            source = resolve_dataset_source(str((data_dir / split).resolve()))
        dataset = MetaDataset(
            source,
            name=f"{data_dir.name}/{split}",
            digest=hashlib.sha256(manifest.read_bytes()).hexdigest()[:12],
        )
        inputs.append(
            DatasetInput(dataset._to_mlflow_entity(), [InputTag("mlflow.data.context", context)])
        )
    client.log_inputs(run_id, datasets=inputs)


def _checkpoint(run_dir: Path) -> ModelCheckpoint:
    return ModelCheckpoint(
        dirpath=run_dir / "checkpoints",
        filename="best",
        monitor="val_macro_f1",
        mode="max",
        save_top_k=1,
        save_last=True,  # last.ckpt at every epoch end: what a rerun resumes from
        enable_version_counter=False,
    )


def _callbacks(config: TrainConfig, run_dir: Path, best, clock: EpochClock) -> list:
    history = EpochHistory(run_dir, config.trainer.max_epochs, clock)
    # the learning rate per epoch in MLflow ("lr-Adam"): with a schedule it is part of the curve
    lr = LearningRateMonitor(logging_interval="epoch")
    progress = EpochProgress(run_dir, config.trainer.max_epochs)
    callbacks = [best, clock, history, EpochLine(history), lr, progress]
    if config.trainer.checkpoint_minutes is not None:
        callbacks.append(
            IntervalCheckpoint(
                run_dir / "checkpoints" / "last.ckpt", config.trainer.checkpoint_minutes
            )
        )
    if config.trainer.early_stop_patience is not None:
        callbacks.append(
            EarlyStopping(
                monitor="val_macro_f1",
                mode="max",
                patience=config.trainer.early_stop_patience,
                min_delta=config.trainer.early_stop_min_delta,
            )
        )
    return callbacks


def _quiet_third_party_notices() -> None:
    """Keep Lightning's and MLflow's notices that do not concern a rex user off the console.

    Their tips, "GPU available: False", "Restoring states from ..." and store-creation lines
    are INFO records; the two warnings filtered here are about uses rex does not make
    (torch's pytree API inside Lightning; an IterableDataset's length under several
    workers, which :class:`~pipeline.training.data.RouteShards` keeps right by splitting
    its shards between the workers). Warnings and errors still show.
    """
    for name in ("lightning.pytorch", "lightning.fabric", "mlflow.store.db.utils", "alembic"):
        logging.getLogger(name).setLevel(logging.WARNING)
    warnings.filterwarnings("ignore", message=r"`isinstance\(treespec, LeafSpec\)` is deprecated")
    warnings.filterwarnings("ignore", message=r"Your `IterableDataset` has `__len__` defined")
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")


def _trainer(config: TrainConfig, logger, callbacks: list) -> L.Trainer:
    return L.Trainer(
        max_epochs=config.trainer.max_epochs,
        accelerator=config.trainer.accelerator,
        devices=config.trainer.devices,
        precision=config.trainer.precision,
        logger=logger,
        callbacks=callbacks,
        deterministic=True,
        reload_dataloaders_every_n_epochs=1,  # a new shuffle every epoch
        log_every_n_steps=config.trainer.log_every_n_steps,
        enable_model_summary=False,
        enable_progress_bar=False,  # EpochLine says one line per epoch instead
    )


def _fit(trainer: L.Trainer, module, data, resume, run: _Run, note: SigtermNote) -> float:
    """Fit (resuming the checkpoint if any); the seconds it took. A stop is resumable.

    SIGTERM is only noted here (``note``) and acted on at the next batch end
    (:class:`~pipeline.training.sigterm_stop.StopAtBatchEnd`).
    """
    started = time.perf_counter()
    try:
        with sigterm_noted(note):
            trainer.fit(module, datamodule=data, ckpt_path=resume.checkpoint if resume else None)
    except (SIGTERMException, Stopped):
        # stopped at a batch end: Lightning marked the MLflow run failed (noted after the
        # last one, the run stays RUNNING, which a rerun resumes alike); checkpoints stay
        raise TrainingInterrupted(
            "training stopped by SIGTERM; rerun the same command to resume from the last "
            f"checkpoint ({run.last_checkpoint})"
        ) from None
    except SystemExit as exc:
        # Lightning answers Ctrl-C by sys.exit(1) from inside its KeyboardInterrupt handler
        # (marking the run failed cannot raise there instead: FailSafeMLFlowLogger)
        if not isinstance(exc.__context__, KeyboardInterrupt):
            raise
        raise TrainingInterrupted(
            "training interrupted (Ctrl-C); rerun the same command to resume from the last "
            f"checkpoint ({run.last_checkpoint})",
            exit_code=130,
        ) from None
    return time.perf_counter() - started


def _finish(
    run: _Run, trainer, module, data, logger, checkpoints, clock, fit_seconds: float
) -> TrainResult:
    """Test the best checkpoint (or the average of the best, when it wins on validation),
    write the files, log and register the model, write the record."""
    config, run_dir, client, run_id = run.config, run.run_dir, logger.experiment, logger.run_id
    best, top = checkpoints
    val_f1 = float(best.best_model_score) if best.best_model_score is not None else float("nan")
    tested, averaging = best.best_model_path, None
    if top is not None:
        averaging = choose_average(
            module, top, best.best_model_path, run.data_dir / "val", config.data.val_limit
        )
    if averaging is not None:
        client.log_metric(run_id, "averaged_val_macro_f1_pct", 100 * averaging.val_macro_f1)
        if averaging.chosen:
            tested, val_f1 = averaging.checkpoint, averaging.val_macro_f1
    trainer.test(module, datamodule=data, ckpt_path=tested, verbose=False)
    test = module.results["test"]

    save_classifier(module.model, run_dir / "classifier.pt", trained_customers=run.customers)
    figure = plot_sequential_confusion(
        test["confusion"], module.class_names, run_dir / "confusion_test.png"
    )
    routes_per_second = module.train_routes / fit_seconds if fit_seconds > 0 else float("nan")
    peak_rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    client.log_metric(run_id, "train_routes_per_second", routes_per_second)
    client.log_metric(run_id, "test_routes", test["routes"])
    client.log_metric(run_id, "peak_rss_mb", peak_rss_mb)
    metrics_file = run_dir / "test_metrics.json"
    _write_json(
        metrics_file,
        {
            "macro_f1": test["macro_f1"],
            "per_class_f1": dict(zip(module.class_names, test["per_class_f1"], strict=True)),
            "f1_per_step": test["f1_per_step"],
            "confusion_per_step": test["confusion"].tolist(),
            "routes": test["routes"],
        },
    )
    client.log_artifact(run_id, str(metrics_file), "metrics")
    client.log_artifact(run_id, str(figure), "figures")
    card_plot = run.data_dir / "class_ratio_train.png"
    if card_plot.exists():
        client.log_artifact(run_id, str(card_plot), "figures")
    client.log_artifact(run_id, str(run_dir / "config.yaml"))
    client.log_artifact(run_id, str(best.best_model_path), "checkpoint")
    client.log_artifact(run_id, str(run_dir / "classifier.pt"), "checkpoint")
    registered = config.tracking.registered_model or f"ec-{run.problem}{run.customers}"
    import mlflow

    mlflow.set_tracking_uri(run.uri)  # log_model is MLflow's fluent API
    model_uri, model_id = log_classifier_model(
        run_id, run_dir / "classifier.pt", module.class_names
    )
    version = register_model(client, registered, run_id, model_uri, model_id)
    client.set_terminated(run_id)

    result = TrainResult(
        run_dir=str(run_dir),
        run_id=run_id,
        tracking_uri=run.uri,
        experiment=config.tracking.experiment,
        problem=run.problem,
        customers=run.customers,
        name=config.name,
        best_checkpoint=str(best.best_model_path),
        classifier=str(run_dir / "classifier.pt"),
        val_macro_f1=val_f1,
        test_macro_f1=float(test["macro_f1"]),
        registered_model=registered,
        model_version=str(version),
        train_routes_per_second=routes_per_second,
        peak_rss_mb=peak_rss_mb,
        epochs=trainer.current_epoch,
        train_routes=data.train_size(),
        precision=config.trainer.precision,
        hardware=hardware(config.trainer.threads),
        train_seconds=clock.total if clock.seconds else None,
        augment=config.data.augment,
        wall_seconds=time.time() - run.started_at,
        data_version=dataset_version(run.data_dir),
        commit=code_commit(),
        commits=list(run.commits),
        data=str(run.data_dir),
        averaging=asdict(averaging) if averaging is not None else None,
    )
    client.log_artifact(run_id, str(run_dir / HISTORY))
    _write_json(run_dir / "run.json", asdict(result))
    return result
