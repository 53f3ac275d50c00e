"""The Table-1 comparison: trained classifiers and annotator baselines on the test and CF splits.

Every row is scored against the dataset's own labels (its annotator is the
ground truth). Classifier time is the batched forward pass over all routes
(collation included, metric bookkeeping and feature building not; the latter
is reported separately). Annotators are slow, so they label the first
``baseline_limit`` routes of each split and their time is scaled to 10K routes.
An annotation that fails counts as wrong, as in the reference.
"""

from __future__ import annotations

import csv
import io
import json
import re
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from pipeline.dataset.shards import Sample, check_dataset, iter_dataset
from pipeline.operations.tracking import prepare_store, tracking_uri
from pipeline.table1.notes import merge_notes
from pipeline.table1.paper import LABELS_NOTE
from pipeline.training.config import cpu_has_native_bf16
from pipeline.training.run_record import read_run

# the package, not its names: the tables import this module for Row without paying torch's import
from rex import model as rex_model
from rex.annotate import annotate_visited, check_annotator_name, make_annotator
from rex.atomic import write_atomic
from rex.errors import RexError
from rex.metrics import macro_f1
from rex.problems.compared import CLASS_NAMES

SPLIT_NAMES = {"test": "actual", "cf": "counterfactual"}
# the CF split again, by whether the counterfactual could still visit every customer
PART_NAMES = {"cf_visits_all": "CF visiting all", "cf_skips": "CF skipping customers"}
COLUMN_NAMES = {**SPLIT_NAMES, **PART_NAMES}
SPLIT_WIDTH = max(map(len, COLUMN_NAMES))  # progress lines keep their columns for every split
ANNOTATOR_BASELINES = ("lkh", "exact", "ortools", "concorde")
PER = 10_000


@dataclass(frozen=True)
class Row:
    """One cell pair of the table: a method on a split."""

    method: str
    kind: str  # "classifier" or "annotator"
    split: str
    macro_f1: float
    seconds_per_10k: float
    routes: int
    note: str = ""


def metric_safe(method: str) -> str:
    """``method`` as MLflow accepts in a metric name: ``ec_ce+dihedral`` -> ``ec_ce-dihedral``
    (MLflow allows letters, digits, ``_ - . / :`` and spaces only)."""
    return re.sub(r"[^\w\-. :/]", "-", method)


def load_split(directory: Path, limit: int | None) -> list[Sample]:
    """The first ``limit`` samples of a split, checked against its manifest."""
    samples = []
    for sample in iter_dataset(directory, checked=True):
        if limit is not None and len(samples) >= limit:
            break
        samples.append(sample)
    return samples


def _flat(sequences) -> np.ndarray:
    return np.concatenate([np.asarray(s, dtype=np.int64) for s in sequences])


def route_count(samples: list[Sample]) -> int:
    """Vehicle routes in ``samples``."""
    return sum(len(s.routes) for s in samples)


def classifier_row(
    run_dir, samples, split, batch_size: int = 512, name: str | None = None
) -> tuple[Row, float]:
    """Score the classifier of training run ``run_dir`` (see :func:`score_classifier`)."""
    run = read_run(run_dir)
    label = name or run.name
    return score_classifier(
        rex_model.load_classifier(run.classifier), label, samples, split, batch_size
    )


def row_names(run_dirs) -> list[str]:
    """One table name per run: its variant, with its directory where variants repeat."""
    names = [read_run(r).name for r in run_dirs]
    return [
        f"{n} ({Path(r).name})" if names.count(n) > 1 else n
        for n, r in zip(names, run_dirs, strict=True)
    ]


WARM_ROUTES = 1000  # classifier times come from at least this many routes after a warm-up


def _timed_classify(model, examples, batch_size: int, dtype=None) -> tuple[list, float, int]:
    """Predictions, and seconds per route over at least ``WARM_ROUTES`` warm routes.

    One untimed pass warms up torch (first-call costs extrapolated to 10K
    routes made a 10-route split look 100x slower); a small split is repeated
    in one list until it holds enough routes and timed in full batches, as a
    large split is (timing it call by call measured the per-call overhead of
    6-route batches, and took minutes).
    """
    predicted = rex_model.classify(model, examples, batch_size=batch_size, dtype=dtype)  # warm-up
    routes = sum(len(p.labels) for p in predicted)
    repeats = max(1, -(-WARM_ROUTES // max(1, routes)))
    timed = list(examples) * repeats
    started = time.perf_counter()
    rex_model.classify(model, timed, batch_size=batch_size, dtype=dtype)
    return predicted, (time.perf_counter() - started) / (repeats * routes), repeats * routes


def classifier_macro_f1(model, samples) -> float:
    """Macro-F1 of ``model`` on the samples' labels, untimed (what a shipped model's check
    recomputes; :func:`score_classifier` is the timed table row)."""
    from rex.model.classifier import check_fits

    check_fits(model, samples[0].instance.problem)
    examples = rex_model.examples_from_many(
        [s.instance for s in samples],
        [s.routes for s in samples],
        join_vehicles=model.config.join_vehicles,
    )
    predicted = rex_model.classify(model, examples)
    truth = _flat(labels for s in samples for labels in s.labels)
    guess = _flat(route for p in predicted for route in p.labels)
    return float(macro_f1(truth, guess, model.config.num_classes))


def score_classifier(model, name: str, samples, split, batch_size: int = 512) -> tuple[Row, float]:
    """Score ``model`` on ``samples``; also returns feature-building s / 10K routes.

    Times are per 10K routes from at least ``WARM_ROUTES`` warm routes, fp32 in the
    row and bf16 in its note, with the number of timed routes.
    """
    import torch

    from rex.model.classifier import check_fits

    if samples:
        check_fits(model, samples[0].instance.problem)
    started = time.perf_counter()
    join = model.config.join_vehicles
    examples = rex_model.examples_from_many(
        [s.instance for s in samples], [s.routes for s in samples], join_vehicles=join
    )
    feature_seconds = time.perf_counter() - started
    predicted, per_route, timed = _timed_classify(model, examples, batch_size)
    _, per_route_bf16, _ = _timed_classify(model, examples, batch_size, torch.bfloat16)
    truth = _flat(labels for s in samples for labels in s.labels)
    guess = _flat(route for p in predicted for route in p.labels)
    routes = route_count(samples)
    score = macro_f1(truth, guess, model.config.num_classes)
    emulated = " (emulated)" if cpu_has_native_bf16() is False else ""  # see bf16_remark
    note = f"timed on {timed} warm routes; bf16 {per_route_bf16 * PER:.2f} s / 10K{emulated}"
    row = Row(name, "classifier", split, score, per_route * PER, routes, note)
    return row, feature_seconds * PER / routes


EMULATED = "s / 10K (emulated)"  # a bf16 time taken on a CPU without native bf16
BF16_REMARK = (
    "bf16 times marked (emulated) were taken on a CPU without native bf16 (AVX2 only), where "
    "bf16 runs about 10x slower than fp32: they are not the model's cost.\n"
)


def table_title(problem: str, customers: int) -> str:
    """The heading of an evaluation's table.md."""
    return f"{problem}-{customers}: macro-F1 and time per 10K routes"


def annotator_row(name: str, samples, split, num_classes: int) -> Row:
    """Score annotator ``name`` on ``samples``; a row noting why when it cannot run here.

    It labels by the samples' own label rules (their ``cvrp_kept`` and ``pctsptw_compared``
    records, else rex's).
    """
    rules = samples[0].label_rules if samples else {}
    try:
        annotator = make_annotator(name, **rules)
    except RexError as exc:
        reason = str(exc).split(";")[0].split(",")[0]
        return Row(
            name, "annotator", split, float("nan"), float("nan"), 0, f"unavailable: {reason}"
        )
    truth, guess, failures = [], [], 0
    started = time.perf_counter()
    for sample in samples:
        try:
            # best-effort counterfactuals are labelled on the customers they visit
            labels = annotate_visited(sample.instance, sample.routes, annotator).labels
        except RexError:
            labels = tuple((-1,) * len(r) for r in sample.labels)  # a failure counts as wrong
            failures += 1
        truth.extend(sample.labels)
        guess.extend(labels)
    seconds = time.perf_counter() - started
    routes = route_count(samples)
    note = f"{failures} failed" if failures else ""
    score = macro_f1(_flat(truth), _flat(guess), num_classes)
    return Row(name, "annotator", split, score, seconds * PER / routes, routes, note)


def markdown_table(rows: list[Row], title: str) -> str:
    """Rows as the paper's Table 1: one line per method, macro-F1 and time per split."""
    splits = [s for s in COLUMN_NAMES if any(r.split == s for r in rows)]
    head = "| method | " + " | ".join(
        f"{COLUMN_NAMES[s]} macro-F1 (%) | {COLUMN_NAMES[s]} s / 10K routes" for s in splits
    )
    lines = [f"### {title}", "", head + " | notes |", "|---" * (1 + 2 * len(splits)) + "|---|"]
    for method in dict.fromkeys(r.method for r in rows):
        cells, notes = [], []
        for split in splits:
            found = [r for r in rows if r.method == method and r.split == split]
            if not found or np.isnan(found[0].macro_f1):
                cells += ["—", "—"]
            else:
                r = found[0]
                cells += [f"{100 * r.macro_f1:.1f}", f"{r.seconds_per_10k:.2f}"]
            notes += [r.note for r in found if r.note]
        lines.append(f"| {method} | " + " | ".join(cells) + f" | {merge_notes(notes)} |")
    return "\n".join(lines) + "\n"


def split_parts(split: str, samples: list[Sample]) -> dict[str, list[Sample]]:
    """The samples a split is scored on: itself, and for CF its two kinds (when both occur)."""
    parts = {split: samples}
    if split == "cf":
        skips = [s for s in samples if s.meta.get("skipped")]
        if skips:
            parts["cf_visits_all"] = [s for s in samples if not s.meta.get("skipped")]
            parts["cf_skips"] = skips
    return {name: part for name, part in parts.items() if part}


def skipping_note(samples: list[Sample]) -> str:
    """One sentence on how many CF routes skip customers (empty when none do)."""
    skips = sum(len(s.routes) for s in samples if s.meta.get("skipped"))
    if not skips:
        return ""
    total = route_count(samples)
    return (
        f"{skips} of {total} counterfactual routes ({100 * skips / total:.1f} %) skip customers "
        "no order could still reach after the alternative edge; they are labelled, and scored, "
        "on the customers they visit.\n"
    )


def csv_table(rows: list[Row]) -> str:
    """Rows as CSV (one line per method and split)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(asdict(rows[0])))
    writer.writeheader()
    writer.writerows(asdict(r) for r in rows)
    return buffer.getvalue()


@dataclass(frozen=True)
class EvaluationResult:
    """Where the table went and its rows."""

    output: str
    table_markdown: str
    rows: list[Row]
    feature_seconds_per_10k: float
    mlflow_run_id: str | None


def evaluate(
    data_dir,
    run_dirs: list,
    output,
    *,
    annotators: tuple[str, ...] = ANNOTATOR_BASELINES,
    limit: int | None = None,
    baseline_limit: int = 200,
    tracking: str | None = None,
    experiment: str = "rex",
    parent_run_id: str | None = None,
    progress=None,
) -> EvaluationResult:
    """Score classifiers and annotators on the test and CF splits and write the table.

    Parameters
    ----------
    data_dir
        Dataset directory with ``test`` (and optionally ``cf``) splits.
    run_dirs
        Training run directories (``jobs/train.py`` outputs).
    output
        Directory for ``table.md``, ``table.csv`` and ``results.json``.
    annotators
        Annotator baselines; one that cannot run here is listed as unavailable.
    limit, baseline_limit
        Routes per split for the classifiers (``None``: all) and the annotators.
    tracking, experiment
        MLflow tracking URI (default as in training) and experiment; ``tracking="off"`` logs nothing.
    parent_run_id
        The MLflow run the evaluation's run is a child of (an experiment's parent run).
    """
    for name in annotators:  # before any split is loaded: a typo must not cost a run of the others
        check_annotator_name(name)
    data_dir, output = Path(data_dir), Path(output)
    check_dataset(data_dir)  # the splits scored are of one config
    output.mkdir(parents=True, exist_ok=True)
    rows, feature_costs, problem, customers, note, labels_by = [], [], None, None, "", None
    names = dict(zip(run_dirs, row_names(run_dirs), strict=True))  # two runs of one variant
    for split in SPLIT_NAMES:
        if not (data_dir / split / "manifest.json").exists():
            continue
        samples = load_split(data_dir / split, limit)
        if not samples:
            continue
        problem, customers = samples[0].instance.problem, samples[0].instance.num_nodes - 1
        labels_by = samples[0].meta.get("annotator")
        num_classes = len(CLASS_NAMES[problem])
        if split == "cf":
            note = skipping_note(samples)
        for part, part_samples in split_parts(split, samples).items():
            for run_dir in run_dirs:
                _say_start(progress, part, names[run_dir], "classifying", len(part_samples))
                row, feature_cost = classifier_row(run_dir, part_samples, part, name=names[run_dir])
                rows.append(row)
                feature_costs.append(feature_cost)
                _say(progress, row)
            for name in annotators:
                # an exact or OR-Tools row on 1,000 routes can take half an hour: say it started
                _say_start(progress, part, name, "labelling", len(part_samples[:baseline_limit]))
                row = annotator_row(name, part_samples[:baseline_limit], part, num_classes)
                if name == labels_by:  # the ground truth is this annotator's own output
                    row = replace(row, note="; ".join(filter(None, [LABELS_NOTE, row.note])))
                rows.append(row)
                _say(progress, row)
    if not rows:
        raise RexError(f"{str(data_dir)!r} has no test or cf split to evaluate")
    title = table_title(problem, customers)
    table = markdown_table(rows, title)
    feature = float(np.mean(feature_costs)) if feature_costs else float("nan")
    features = (
        f"Classifier features (state walk per route) cost {feature:.2f} s / 10K routes on top; "
        if feature_costs
        else ""
    )
    labelled = f"annotators labelled the first {baseline_limit} instances of each split"
    table += f"\n{features}{labelled if features else labelled.capitalize()}.\n"
    table += note
    if any(EMULATED in r.note for r in rows):
        table += BF16_REMARK
    write_atomic(output / "table.md", table)
    write_atomic(output / "table.csv", csv_table(rows))
    write_atomic(
        output / "results.json",
        json.dumps({"rows": [asdict(r) for r in rows], "feature_seconds_per_10k": feature}),
    )
    context = {
        "data": str(data_dir),
        "limit": limit,
        "baseline_limit": baseline_limit,
        "annotators": ",".join(annotators),
        "labels_by": labels_by,
        "trained_runs": [read_run(r).run_id for r in run_dirs],
    }
    run_id = (
        None
        if tracking == "off"
        else _log(output, rows, problem, customers, tracking, experiment, context, parent_run_id)
    )
    return EvaluationResult(str(output), table, rows, feature, run_id)


def _say_start(progress, split: str, method: str, verb: str, routes: int) -> None:
    if progress is not None:
        print(
            f"{split:>{SPLIT_WIDTH}} {method:<22} {verb} {routes} routes ...",
            file=progress,
            flush=True,
        )


def _say(progress, row: Row) -> None:
    if progress is not None:
        print(
            f"{row.split:>{SPLIT_WIDTH}} {row.method:<22} macro-F1 {100 * row.macro_f1:5.1f} %  "
            f"{row.seconds_per_10k:9.2f} s / 10K routes  {row.note}",
            file=progress,
            flush=True,
        )


def _log(
    output: Path, rows: list[Row], problem, customers, tracking, experiment, context, parent=None
) -> str:
    from mlflow.tracking import MlflowClient

    uri = tracking_uri(tracking)
    experiment_id = prepare_store(uri, experiment)  # before any client opens a new store
    client = MlflowClient(uri)
    trained = context.pop("trained_runs")
    run = client.create_run(
        experiment_id,
        run_name=f"evaluate {problem}{customers}",
        tags={
            "kind": "evaluation",
            "problem": problem,
            "customers": str(customers),
            "labels_by": str(context["labels_by"]),
            # the training runs it scored, for the UI and for the report
            "trained_runs": ",".join(trained),
            **({"mlflow.parentRunId": parent} if parent else {}),
        },
    )
    for key, value in context.items():
        client.log_param(run.info.run_id, key, value)
    for i, trained_id in enumerate(trained):
        client.log_param(run.info.run_id, f"classifier_run.{i}", trained_id)
    for r in rows:
        if not np.isnan(r.macro_f1):
            key = f"{metric_safe(r.method)}.{r.split}"
            client.log_metric(run.info.run_id, f"macro_f1_pct.{key}", 100 * r.macro_f1)
            client.log_metric(run.info.run_id, f"s_per_10k.{key}", r.seconds_per_10k)
    for name in ("table.md", "table.csv", "results.json"):
        client.log_artifact(run.info.run_id, str(output / name))
    client.set_terminated(run.info.run_id)
    return run.info.run_id
