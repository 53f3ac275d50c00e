"""Table 1 of one problem: the evaluation's scores beside the paper's, with how each row was made.

:func:`table1_markdown` joins three records that already exist: the
evaluation's ``results.json`` (macro-F1 and time per 10K routes on the actual
and counterfactual splits), every training run's ``run.json`` (training
instances, epochs, precision, hardware, wall time) and the paper's Table 1
(:data:`pipeline.paper.PAPER`). Nothing is recomputed here.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from pipeline.evaluation import Row
from pipeline.paper import paper_f1
from pipeline.training import TrainResult, read_run
from rex.errors import RexError


@dataclass(frozen=True)
class MethodLine:
    """One line of the table: a method's scores and, for a classifier, its training."""

    method: str
    kind: str
    actual: Row | None
    counterfactual: Row | None
    run: TrainResult | None = None


def _train_instances(run: TrainResult | None) -> str:
    """Training instances, with the augmentation when there was one ("128,000 x8 dihedral")."""
    if run is None or not run.train_routes:
        return "—"
    if run.augment and run.augment != "none":
        return f"{run.train_routes:,} x8 {run.augment}"
    return f"{run.train_routes:,}"


def read_rows(evaluation_dir: str | Path) -> list[Row]:
    """The rows of an evaluation (``results.json`` written by ``jobs/evaluate.py``)."""
    path = Path(evaluation_dir) / "results.json"
    try:
        return [Row(**r) for r in json.loads(path.read_text())["rows"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RexError(f"{str(path)!r} is not an evaluation's results.json: {exc}") from None


def method_lines(rows: list[Row], runs: list[TrainResult]) -> list[MethodLine]:
    """Rows grouped by method, classifiers first, in the order they were evaluated."""
    by_name = {run.name: run for run in runs}
    order: list[str] = []
    for row in rows:
        if row.method not in order:
            order.append(row.method)
    lines = []
    for method in order:
        mine = [r for r in rows if r.method == method]
        split = {r.split: r for r in mine}
        lines.append(
            MethodLine(
                method, mine[0].kind, split.get("test"), split.get("cf"), by_name.get(method)
            )
        )
    return sorted(lines, key=lambda line: line.kind != "classifier")


def validation_curves(runs: list[TrainResult]) -> dict[str, list[tuple[int, float]]]:
    """Each run's validation macro-F1 per epoch, from its MLflow run (epoch 1 = first)."""
    from mlflow.tracking import MlflowClient

    curves = {}
    for run in runs:
        history = MlflowClient(run.tracking_uri).get_metric_history(run.run_id, "val_macro_f1")
        # one point per epoch; a resumed run may log an epoch again: keep the last
        by_epoch = {}
        for metric in sorted(history, key=lambda m: (m.step, m.timestamp)):
            by_epoch[metric.step] = metric.value
        steps = sorted(by_epoch)
        curves[run.name] = [(e + 1, by_epoch[s]) for e, s in enumerate(steps)]
    return curves


def _percent(value: float | None) -> str:
    return "—" if value is None or math.isnan(value) else f"{100 * value:.1f}"


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return "—"
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"


def table1_markdown(
    problem: str,
    customers: int,
    evaluation_dirs: str | Path | list[str | Path],
    run_dirs: list[str | Path],
) -> str:
    """Markdown of one problem's Table 1 (see the module docstring).

    ``evaluation_dirs`` may name several evaluations (e.g. the classifiers now and the
    annotator baselines of an earlier run); their rows are joined in order.
    """
    if isinstance(evaluation_dirs, (str, Path)):
        evaluation_dirs = [evaluation_dirs]
    rows = [row for d in evaluation_dirs for row in read_rows(d)]
    runs = [read_run(d) for d in run_dirs]
    lines = [
        f"### {problem.upper()}-{customers}: macro-F1 (%) on actual and counterfactual routes",
        "",
        "| method | actual | paper | vs paper (pp) | counterfactual | routes scored (actual / CF) "
        "| s / 10K actual routes | train instances | epochs | precision | train wall time "
        "| hardware |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for line in method_lines(rows, runs):
        ours = line.actual.macro_f1 if line.actual else None
        paper = paper_f1(problem, customers, line.method)
        delta = (
            "—"
            if ours is None or paper is None or math.isnan(ours)
            else f"{100 * ours - paper:+.1f}"
        )
        speed = line.actual.seconds_per_10k if line.actual else None
        run = line.run
        lines.append(
            "| "
            + " | ".join(
                [
                    line.method,
                    _percent(ours),
                    "—" if paper is None else f"{paper:.1f}",
                    delta,
                    _percent(line.counterfactual.macro_f1 if line.counterfactual else None),
                    f"{line.actual.routes if line.actual else '—'} / "
                    f"{line.counterfactual.routes if line.counterfactual else '—'}",
                    "—" if speed is None or math.isnan(speed) else f"{speed:.2f}",
                    _train_instances(run),
                    str(run.epochs) if run else "—",
                    (run.precision or "—") if run else "—",
                    _duration(run.train_seconds) if run else "—",
                    (run.hardware or "—") if run else "—",
                ]
            )
            + " |"
        )
    notes = [
        f"- {line.method}: {line.actual.note}"
        for line in method_lines(rows, runs)
        if line.actual is not None and line.actual.note
    ]
    if notes:
        lines += ["", "Notes on the actual-route rows:", "", *notes]
    return "\n".join(lines) + "\n"
