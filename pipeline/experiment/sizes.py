"""Routes larger than training: a classifier scored on another size's test split.

An experiment's ``sizes`` section declares rows. Each scores one classifier on the
first ``limit`` routes of a dataset's test split (a dataset of the experiment, for
example the N = 50 recipe made at 100 customers) and, where the row names one, the
classifier trained at that size on the same routes beside it. A classifier is a
training of the experiment (``tsptw50/ec_ce``) or a shipped one
(``shipped:tsptw20/ec_ce``, :mod:`rex.model.shipped`); a training whose record keeps
no weights is taken from the shipped model of the same name.

Each row's result is one JSON record (``<out>/<row>.json``) with the classifiers'
file digests: a rerun scores a row again only when a classifier changed. A row whose own
classifier is there is scored while the one beside it is still training (its record keeps
no ``beside``), and scored again once that one is there. The table
(``<out>/sizes.md``) is rewritten from the records, and so is its section of a
README when the experiment names one.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

from pipeline.markdown_section import replace_between
from rex.atomic import write_atomic
from rex.errors import RexError

SHIPPED = "shipped:"  # prefix of a shipped classifier's name in a size row
BEGIN = "<!-- sizes: rewritten by jobs/experiment.py from {out} -->"
END = "<!-- end of sizes -->"


@dataclass(frozen=True)
class ClassifierRef:
    """A size row's classifier: a training step of the experiment, or a shipped name."""

    text: str  # as the experiment file gives it
    training: object | None = None  # pipeline.experiment.spec.TrainingStep
    shipped: str | None = None

    def path(self) -> Path | None:
        """The classifier file, or None while there is none (not trained, not shipped)."""
        from rex.model.shipped import shipped_dir

        if self.training is not None:
            finished = self.training.finished_dir()
            if finished is not None and (finished / "classifier.pt").exists():
                return finished / "classifier.pt"
        try:  # a committed record keeps figures, not weights: the shipped model of its name
            return shipped_dir(self.shipped or self.training.key) / "classifier.pt"
        except RexError:
            return None

    def waiting_reason(self) -> str:
        """Why :meth:`path` is None, for the table and the status."""
        if self.training is not None:
            if self.training.finished_dir() is None:
                return f"waiting for the training {self.training.key}"
            return f"the record of {self.training.key} keeps no weights and it is not shipped"
        return f"waiting for {self.shipped} to be shipped (models/)"


@dataclass(frozen=True)
class SizeStep:
    """Score one row: ``classifier`` (and ``beside``) on ``dataset``'s test split."""

    name: str
    dataset: object  # pipeline.experiment.spec.DatasetStep
    classifier: ClassifierRef
    beside: ClassifierRef | None
    limit: int
    out: Path  # the sizes table's directory

    @property
    def key(self) -> str:
        """``sizes/<name>``: the step's name in progress and status."""
        return f"sizes/{self.name}"

    @property
    def record_path(self) -> Path:
        """``<out>/<name>.json``: the row's result."""
        return self.out / f"{self.name}.json"

    @property
    def refs(self) -> tuple[ClassifierRef, ...]:
        """The row's classifiers: its own, then the one beside it."""
        return (self.classifier,) if self.beside is None else (self.classifier, self.beside)

    def waiting_reason(self) -> str | None:
        """Why the row cannot be scored now (its own classifier missing), else None."""
        if self.classifier.path() is None:
            return self.classifier.waiting_reason()
        return None

    def beside_waiting(self) -> str | None:
        """Why the classifier beside it is not there yet (the row is scored without it),
        else None."""
        if self.beside is not None and self.beside.path() is None:
            return self.beside.waiting_reason()
        return None

    def paths(self) -> list[str | None]:
        """The classifier files to score, in :attr:`refs` order (None for one not there)."""
        return [None if (path := r.path()) is None else str(path) for r in self.refs]

    def current_record(self) -> dict | None:
        """Its record, when it was scored with the classifier files there now (one beside it
        that is not there yet left out), routes and limit, so a rerun skips it; else None."""
        record = read_record(self.record_path)
        if record is None or record.get("limit") != self.limit:
            return None
        if record.get("data") != str(Path(self.dataset.config.output) / "test"):
            return None
        scored = [record.get("classifier"), record.get("beside")][: len(self.refs)]
        if len(self.refs) == 1 and record.get("beside"):
            return None  # a row that lost its beside classifier in the experiment file
        for ref, entry in zip(self.refs, scored, strict=True):
            path = ref.path()
            if path is None and entry is None:
                continue  # not there yet, and not scored
            if path is None or entry is None or entry.get("sha256") != file_digest(path):
                return None
        return record

    def is_current(self) -> bool:
        """Whether :meth:`current_record` finds one."""
        return self.current_record() is not None


@dataclass(frozen=True)
class ScoredClassifier:
    """One classifier's figure in a size row."""

    ref: str
    file: str
    sha256: str
    trained_customers: int | None
    macro_f1: float


def file_digest(path: Path) -> str:
    """The sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def read_record(path: Path) -> dict | None:
    """A row's JSON record, or None when it is missing or unreadable (scored again)."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def score_row(step: SizeStep, paths: list[str | None]) -> str:
    """Score the row's classifiers (files ``paths``, in :attr:`SizeStep.refs` order; None
    for one beside it that is not there yet) on the same routes and write its record
    atomically; the record's path.

    Raises
    ------
    RexError
        When the split has no routes, or a classifier is for another problem.
    """
    from pipeline.table1.evaluation import classifier_macro_f1, load_split, route_count
    from rex.model import load_classifier

    data = Path(step.dataset.config.output) / "test"
    samples = load_split(data, step.limit)
    if not samples:
        raise RexError(f"size row {step.name}: the test split of {data} holds no routes")
    scored = []
    for ref, path in zip(step.refs, paths, strict=True):
        if path is None:
            scored.append(None)
            continue
        model = load_classifier(path)
        scored.append(
            ScoredClassifier(
                ref.text,
                _as_given(Path(path)),
                file_digest(Path(path)),
                getattr(model, "trained_customers", None),
                classifier_macro_f1(model, samples),
            )
        )
    config = step.dataset.config
    record = {
        "name": step.name,
        "problem": config.problem,
        "customers": config.customers,
        "data": str(data),
        "limit": step.limit,
        "samples": len(samples),
        "routes": route_count(samples),
        "classifier": asdict(scored[0]),
        "beside": asdict(scored[1]) if len(scored) > 1 and scored[1] is not None else None,
    }
    write_atomic(step.record_path, json.dumps(record, indent=1) + "\n")
    return str(step.record_path)


def _as_given(path: Path) -> str:
    """``path`` as a committed record names it, with no machine's folders: relative to the
    working directory (the experiment's root) when inside it; a model in the package's own
    ``models/`` as ``models/...`` (a Ray job reads them from its copy of the code, under
    /tmp/ray); else as given."""
    import os

    from rex.model.shipped import models_dir

    bases = [Path.cwd()]
    if not os.environ.get("REX_MODELS"):  # the repository's models/, wherever the code runs
        bases.append(models_dir().parent)
    for base in bases:
        try:
            return path.resolve().relative_to(base.resolve()).as_posix()
        except ValueError:
            continue
    return str(path)


def _percent(value: float) -> str:
    return f"{100 * value:.1f}"


def sizes_markdown(steps: list[SizeStep]) -> str:
    """The table of every row: its record's figures, or why it waits."""
    lines = [
        "| problem | classifier | trained on N | scored on N | routes | macro-F1 (%) "
        "| trained at that N (%) | difference (pp) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    waiting = []
    for step in steps:
        config = step.dataset.config
        record = step.current_record()
        if record is None:
            reason = step.waiting_reason() or "not scored yet"
            waiting.append(
                f"- {step.name} ({step.classifier.text} on N = {config.customers}): {reason}"
            )
            continue
        own, beside = record["classifier"], record.get("beside")
        trained = own["trained_customers"] if own["trained_customers"] is not None else "?"
        at_size = difference = "—"
        if beside:
            at_size = f"{_percent(beside['macro_f1'])} ({beside['ref']})"
            difference = f"{100 * (own['macro_f1'] - beside['macro_f1']):+.1f}"
        elif step.beside is not None:  # scored alone meanwhile
            at_size = step.beside_waiting() or "not scored yet"
        lines.append(
            f"| {config.problem.upper()} | {own['ref']} | {trained} | {record['customers']} "
            f"| {record['routes']:,} | {_percent(own['macro_f1'])} | {at_size} | {difference} |"
        )
    text = (
        "Macro-F1 of a classifier on the first routes of a test split made with its recipe "
        "at another size, and of the classifier trained at that size on the same routes.\n\n"
        + "\n".join(lines)
        + "\n"
    )
    if waiting:
        text += "\nNot scored yet:\n\n" + "\n".join(waiting) + "\n"
    return text


def write_sizes(steps: list[SizeStep], out: Path, readme: str | None) -> Path:
    """Write ``<out>/sizes.md`` and, when given, the sizes section of ``readme`` (between
    its markers, or appended with them); the table's path."""
    table = sizes_markdown(steps)
    path = write_atomic(Path(out) / "sizes.md", "# Routes larger than training\n\n" + table)
    if readme:
        replace_section(Path(readme), BEGIN.format(out=out), table)
    return path


def replace_section(path: Path, begin: str, body: str) -> None:
    """Put ``body`` between ``begin`` and :data:`END` in the markdown file ``path``
    (appending a section with both when the file has none); the rest is kept."""
    text = path.read_text() if path.exists() else ""
    replaced = replace_between(text, begin, END, body)
    if replaced is None:
        replaced = (
            text.rstrip("\n")
            + ("\n\n" if text else "")
            + "## Routes larger than training\n\n"
            + f"{begin}\n{body}{END}\n"
        )
    write_atomic(path, replaced)
