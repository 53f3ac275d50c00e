"""An experiment declared in one file: its datasets, trainings and Table-1 tables.

An experiment config (``configs/experiments/*.yaml``) names

- ``datasets``: dataset configs (``configs/data/*.yaml``) with overrides;
- ``variants``: model configs (``configs/model/*.yaml``) with overrides and the
  Ray resources (CPUs, GPUs) one training of it asks for;
- ``tables``: per table, its dataset, the variants trained on it, the
  annotator baselines, where the table goes (``results/table1/<table>``) and
  which variants are shipped (``ship``, into ``<models>/<table>/<variant>``);
- ``sizes``: optionally, classifiers scored on test splits of another size
  (:mod:`pipeline.experiment.sizes`).

:func:`plan` turns it into steps (one per dataset, training and table) and
says which are done: a dataset whose manifests list every shard, a training
whose run directory (or committed run record, ``<out>/runs/<variant>``) holds
a finished ``run.json``, a table whose evaluation scored every run.
:mod:`pipeline.experiment.runner` runs the steps that are not.

Everything is checked before anything runs (:func:`load_experiment`): an
unknown key, variant or override, a missing config file, a table naming an
unknown dataset or variant.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from pipeline.dataset.config import ConfigError, DataConfig, load_config, load_structured
from pipeline.experiment.sizes import SHIPPED, ClassifierRef, SizeStep
from pipeline.training.config import TrainConfig, load_train_config

#: the annotator baselines a table scores unless told otherwise
DEFAULT_BASELINES = ["lkh", "exact", "ortools", "concorde"]


@dataclass
class DatasetEntry:
    """A dataset of the experiment: its config file, overrides (its output among them) and
    how many shard makers it asks for."""

    config: str = ""
    overrides: list[str] = field(default_factory=list)
    workers: int | None = None  # shard makers (None: one per CPU of the cluster)


@dataclass
class VariantEntry:
    """A classifier variant: its model config, overrides, and what one training asks of Ray."""

    model: str = ""
    overrides: list[str] = field(default_factory=list)
    cpus: float = 1.0
    gpus: float = 0.0


@dataclass
class TableEntry:
    """One Table-1 table: a dataset, the variants trained on it, baselines, where it goes.

    ``reuse_annotators``: an earlier evaluation directory whose annotator rows the
    table takes instead of labelling again (they do not depend on the classifiers).
    """

    dataset: str = ""
    variants: list[str] = field(default_factory=list)
    out: str = ""
    baselines: list[str] = field(default_factory=lambda: list(DEFAULT_BASELINES))
    baseline_limit: int = 500
    limit: int | None = None
    reuse_annotators: str | None = None
    # overrides every training of this table gets (after the experiment's and the variant's)
    train_overrides: list[str] = field(default_factory=list)
    # overrides of one variant on this table only (its training size or precision here)
    variant_overrides: dict[str, list[str]] = field(default_factory=dict)
    # variants whose classifiers are shipped, once trained, into <models>/<table>/<variant>
    ship: list[str] = field(default_factory=list)


@dataclass
class SizeRowEntry:
    """One row of the sizes table: ``classifier`` (a training ``<table>/<variant>`` of the
    experiment or ``shipped:<name>``) on the first ``limit`` routes of ``dataset``'s test
    split, and ``beside`` it, when given, the classifier trained at that size."""

    classifier: str = ""
    dataset: str = ""
    beside: str | None = None
    limit: int = 1000


@dataclass
class SizesEntry:
    """The sizes table: its rows, its directory and the README whose section it rewrites."""

    out: str = ""
    readme: str | None = None
    rows: dict[str, SizeRowEntry] = field(default_factory=dict)


@dataclass
class TrackingEntry:
    """Where the experiment's MLflow runs go (default: the trainings' own default store)."""

    uri: str | None = None
    experiment: str = "rex"


@dataclass
class ExperimentConfig:
    """A whole experiment (module docstring)."""

    name: str = "experiment"
    runs: str = "runs/experiments"  # training run directories: <runs>/<name>/<table>/<variant>
    models: str = "models"  # where the tables' ``ship`` variants go: <models>/<table>/<variant>
    # where each dataset's card, class-ratio figure and manifest summary are copied when its
    # job ends (<cards>/<dataset>, e.g. results/datasets, so they go on record); None: not
    cards: str | None = None
    tracking: TrackingEntry = field(default_factory=TrackingEntry)
    train_overrides: list[str] = field(default_factory=list)  # every training gets these
    # how many trainings may run while a dataset is being made (None: as many as fit): on
    # two cores, 1 leaves the next dataset a core instead of queueing it behind two trainings
    trainings_beside_datasets: int | None = None
    datasets: dict[str, DatasetEntry] = field(default_factory=dict)
    variants: dict[str, VariantEntry] = field(default_factory=dict)
    tables: dict[str, TableEntry] = field(default_factory=dict)
    sizes: SizesEntry = field(default_factory=SizesEntry)
    # trainings (``<table>/<variant>``) run again though a committed record stands in for
    # them: a row whose record keeps no weights is retrained to be shipped
    retrain: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class DatasetStep:
    """Make (or finish) one dataset."""

    name: str
    config: DataConfig
    workers: int | None

    @property
    def key(self) -> str:
        """``data/<name>``: the step's name in progress and status (a table may share the name)."""
        return f"data/{self.name}"


@dataclass(frozen=True)
class TrainingStep:
    """Train one variant for one table (or use its committed record)."""

    table: str
    variant: str
    config: TrainConfig
    data: str
    cpus: float
    gpus: float
    # <table out>/runs: a committed record of this variant stands in for the run (None: none
    # does, the variant is trained again; ``retrain`` in the experiment file)
    records: Path | None
    problem: str = ""  # of its dataset

    @property
    def key(self) -> str:
        """``<table>/<variant>``: the step's name in progress and status."""
        return f"{self.table}/{self.variant}"

    @property
    def run_dir(self) -> Path:
        """Where the training runs (its checkpoints, MLflow run, run.json)."""
        return Path(self.config.output)

    def finished_dir(self) -> Path | None:
        """The run directory, or else the table's committed record of this variant (a
        ``runs/*/run.json`` whose name is the variant's), that holds a finished run."""
        if (self.run_dir / "run.json").exists():
            return self.run_dir
        if self.records is None:
            return None
        for path in sorted(self.records.glob("*/run.json")):
            try:
                name = json.loads(path.read_text()).get("name")
            except ValueError:
                continue
            if name == self.variant:
                return path.parent
        return None


@dataclass(frozen=True)
class TableStep:
    """Evaluate one table's runs and annotators, write its table and figures."""

    name: str
    entry: TableEntry
    dataset: DatasetStep
    trainings: tuple[TrainingStep, ...]

    @property
    def key(self) -> str:
        """``table/<name>``: the step's name in progress and status."""
        return f"table/{self.name}"


@dataclass(frozen=True)
class ShipStep:
    """Ship one table's trained classifier into ``out`` (``<models>/<table>/<variant>``)."""

    training: TrainingStep
    dataset: DatasetStep
    out: Path

    @property
    def key(self) -> str:
        """``ship/<table>/<variant>``: the step's name in progress and status."""
        return f"ship/{self.training.key}"

    def run_dir(self) -> Path | None:
        """The finished training run whose weights are here to ship, else None."""
        finished = self.training.finished_dir()
        if finished is None or not (finished / "classifier.pt").exists():
            return None
        return finished

    def is_current(self) -> bool:
        """Whether ``out`` holds the model of the training's finished run (by its run id)."""
        from pipeline.operations.shipped import shipped_run_id

        finished = self.training.finished_dir()
        if finished is None:
            return False
        run_id = json.loads((finished / "run.json").read_text()).get("run_id")
        return run_id is not None and shipped_run_id(self.out) == run_id


@dataclass(frozen=True)
class Plan:
    """Every step of an experiment, in the order they depend on each other."""

    config: ExperimentConfig
    datasets: tuple[DatasetStep, ...]
    trainings: tuple[TrainingStep, ...]
    tables: tuple[TableStep, ...]
    sizes: tuple[SizeStep, ...] = ()
    ships: tuple[ShipStep, ...] = ()

    @property
    def max_cpus(self) -> float:
        """The most CPUs one step asks for (a cluster with fewer cannot run it)."""
        return max((t.cpus for t in self.trainings), default=1.0)

    @property
    def max_gpus(self) -> float:
        """The most GPUs one step asks for."""
        return max((t.gpus for t in self.trainings), default=0.0)


def load_experiment(path: str | Path, overrides: list[str] | None = None) -> Plan:
    """Read an experiment config and check everything it names; its :class:`Plan`.

    Raises
    ------
    ConfigError
        For an unknown key, a missing config file, an unknown variant, dataset or
        override, or a resource request that is not positive; the message names it.
    """
    config: ExperimentConfig = load_structured(ExperimentConfig, path, overrides, "experiment")
    if not config.tables:
        raise ConfigError(f"experiment {config.name!r} declares no tables")
    if config.trainings_beside_datasets is not None and config.trainings_beside_datasets < 0:
        raise ConfigError(
            "trainings_beside_datasets must be >= 0 or null (no cap), got "
            f"{config.trainings_beside_datasets}"
        )
    datasets = {}
    for name, entry in config.datasets.items():
        if not entry.config:
            raise ConfigError(f"datasets.{name}.config: a dataset config file is required")
        try:
            data = load_config(entry.config, entry.overrides)
        except ConfigError as exc:
            raise ConfigError(f"datasets.{name}: {exc}") from None
        datasets[name] = DatasetStep(name, data, entry.workers)
    for name, entry in config.variants.items():
        if not entry.model or not Path(entry.model).is_file():
            raise ConfigError(f"variants.{name}.model: model config {entry.model!r} does not exist")
        if entry.cpus <= 0 or entry.gpus < 0:
            raise ConfigError(
                f"variants.{name}: cpus must be > 0 and gpus >= 0, got {entry.cpus} and {entry.gpus}"
            )
    declared = {
        f"{table}/{variant}" for table, e in config.tables.items() for variant in e.variants
    }
    unknown = sorted(set(config.retrain) - declared)
    if unknown:
        raise ConfigError(
            f"retrain names {unknown[0]!r}, not one of the experiment's trainings "
            f"(<table>/<variant>): {sorted(declared)}"
        )
    trainings, tables, ships = [], [], []
    for table, entry in config.tables.items():
        if entry.dataset not in datasets:
            raise ConfigError(
                f"tables.{table}.dataset {entry.dataset!r}: not one of the experiment's "
                f"datasets {sorted(datasets)}"
            )
        if not entry.out:
            raise ConfigError(f"tables.{table}.out: the table's output directory is required")
        dataset = datasets[entry.dataset]
        stray = sorted(set(entry.variant_overrides) - set(entry.variants))
        if stray:
            raise ConfigError(
                f"tables.{table}.variant_overrides names {stray[0]!r}, not one of its variants"
            )
        steps = []
        for variant in entry.variants:
            if variant not in config.variants:
                raise ConfigError(
                    f"tables.{table}.variants: unknown variant {variant!r}; declared: "
                    f"{sorted(config.variants)}"
                )
            steps.append(_training(config, table, entry, variant, dataset))
        stray = sorted(set(entry.ship) - set(entry.variants))
        if stray:
            raise ConfigError(f"tables.{table}.ship names {stray[0]!r}, not one of its variants")
        trainings += steps
        tables.append(TableStep(table, entry, dataset, tuple(steps)))
        ships += [
            ShipStep(t, dataset, Path(config.models) / table / t.variant)
            for t in steps
            if t.variant in entry.ship
        ]
    sizes = _size_steps(config.sizes, datasets, {t.key: t for t in trainings})
    used = {t.dataset.name for t in tables} | {s.dataset.name for s in sizes}
    return Plan(
        config,
        tuple(d for n, d in datasets.items() if n in used),
        tuple(trainings),
        tuple(tables),
        sizes,
        tuple(ships),
    )


def _size_steps(entry: SizesEntry, datasets: dict, trainings: dict) -> tuple[SizeStep, ...]:
    """The sizes table's rows, each classifier and dataset it names checked now."""
    if not entry.rows:
        return ()
    if not entry.out:
        raise ConfigError("sizes.out: the sizes table's output directory is required")
    steps = []
    for name, row in entry.rows.items():
        where = f"sizes.rows.{name}"
        if row.dataset not in datasets:
            raise ConfigError(
                f"{where}.dataset {row.dataset!r}: not one of the experiment's datasets "
                f"{sorted(datasets)}"
            )
        dataset = datasets[row.dataset]
        if dataset.config.splits.test < 1:
            raise ConfigError(f"{where}.dataset {row.dataset!r} has no test split to score on")
        if row.limit < 1:
            raise ConfigError(f"{where}.limit={row.limit}: expected >= 1")
        refs = [_classifier_ref(f"{where}.classifier", row.classifier, trainings, dataset)]
        if row.beside is not None:
            refs.append(_classifier_ref(f"{where}.beside", row.beside, trainings, dataset))
        steps.append(
            SizeStep(
                name, dataset, refs[0], refs[1] if row.beside else None, row.limit, Path(entry.out)
            )
        )
    return tuple(steps)


def _classifier_ref(where: str, text: str, trainings: dict, dataset: DatasetStep) -> ClassifierRef:
    """A training of the experiment or a shipped classifier, for the problem of ``dataset``."""
    if text.startswith(SHIPPED):
        name = text[len(SHIPPED) :].strip("/")
        if len(name.split("/")) != 2 or not all(name.split("/")):
            raise ConfigError(f"{where} {text!r}: expected shipped:<table>/<variant>")
        return ClassifierRef(text, shipped=name)
    if text not in trainings:
        raise ConfigError(
            f"{where} {text!r}: not a training of the experiment ({', '.join(sorted(trainings))}) "
            f"nor shipped:<table>/<variant>"
        )
    training = trainings[text]
    if training.problem != dataset.config.problem:
        raise ConfigError(
            f"{where} {text!r} is a {training.problem} classifier; dataset "
            f"{dataset.name!r} is {dataset.config.problem}"
        )
    return ClassifierRef(text, training=training)


def _training(config, table, entry: TableEntry, variant: str, dataset: DatasetStep):
    """The training step of ``variant`` on ``table``'s dataset (its config checked now)."""
    spec = config.variants[variant]
    run_dir = Path(config.runs) / config.name / table / variant
    tracking = [f"tracking.experiment={config.tracking.experiment}"]
    if config.tracking.uri:
        tracking.append(f"tracking.uri={config.tracking.uri}")
    overrides = [
        *config.train_overrides,
        *spec.overrides,
        *entry.train_overrides,
        *entry.variant_overrides.get(variant, []),
        *tracking,
        f"name={variant}",
        f"output={run_dir}",
    ]
    try:
        train = load_train_config(spec.model, overrides)
    except ConfigError as exc:
        raise ConfigError(f"tables.{table} variant {variant}: {exc}") from None
    return TrainingStep(
        table,
        variant,
        train,
        dataset.config.output,
        spec.cpus,
        spec.gpus,
        None if f"{table}/{variant}" in config.retrain else Path(entry.out) / "runs",
        dataset.config.problem,
    )
