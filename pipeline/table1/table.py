"""Table 1 of one problem: the evaluation's scores beside the paper's, with how each row was made.

:func:`table1_markdown` joins three records that already exist: the
evaluation's ``results.json`` (macro-F1 and time per 10K routes on the actual
and counterfactual splits), every training run's ``run.json`` (training
instances, epochs, precision, hardware, wall time) and the paper's Table 1
(:data:`pipeline.table1.paper.PAPER`), with each run's training against validation
figures from its ``history.json`` (:mod:`pipeline.table1.fit`). Nothing is recomputed here.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

from pipeline.operations.tracking import macro_f1_history
from pipeline.table1.evaluation import BF16_REMARK, EMULATED, Row
from pipeline.table1.fit import fit_markdown, fit_of, fit_points
from pipeline.table1.paper import paper_f1, paper_size, task_difference
from pipeline.training.run_record import TrainResult, read_history, read_run
from rex.atomic import write_atomic
from rex.errors import RexError
from rex.wall_time import wall_time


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


SCORED_RUNS = "scored_runs.json"  # beside results.json: table name -> training run id


def scored_rows(evaluation_dir: str | Path, run_dirs) -> dict[str, list[Row]]:
    """Rows of ``evaluation_dir`` for the runs it scored already, by run directory.

    A run counts as scored when the evaluation recorded the same training run id
    under its table name; the others (new, retrained, renamed) are not returned.
    """
    from pipeline.table1.evaluation import row_names

    path = Path(evaluation_dir) / SCORED_RUNS
    if not path.exists() or not (Path(evaluation_dir) / "results.json").exists():
        return {}
    scored = json.loads(path.read_text())
    rows = read_rows(evaluation_dir)
    kept = {}
    for run_dir, name in zip(run_dirs, row_names(run_dirs), strict=True):
        mine = [r for r in rows if r.kind == "classifier" and r.method == name]
        if mine and scored.get(name) == read_run(run_dir).run_id:
            kept[run_dir] = mine
    return kept


def merge_evaluation(evaluation_dir, new_dir, run_dirs, kept: dict[str, list[Row]], title: str):
    """``evaluation_dir`` := the ``kept`` rows, then the rows just scored in ``new_dir``.

    Without kept rows ``new_dir`` simply replaces ``evaluation_dir`` (evaluate's own
    table.md with its notes); with some, results.json, table.md and table.csv are
    rewritten from both, atomically. Either way :data:`SCORED_RUNS` records the run
    id of every run in the table, and ``new_dir`` is gone afterwards.
    """
    import shutil

    from pipeline.table1.evaluation import csv_table, markdown_table, row_names

    evaluation_dir, new_dir = Path(evaluation_dir), Path(new_dir)
    if not kept:
        if evaluation_dir.exists():
            shutil.rmtree(evaluation_dir)
        new_dir.rename(evaluation_dir)
    else:
        new = json.loads((new_dir / "results.json").read_text()) if new_dir.exists() else {}
        rows = [r for d in run_dirs for r in kept.get(d, [])]
        rows += [Row(**r) for r in new.get("rows", [])]
        feature = new.get("feature_seconds_per_10k", float("nan"))
        if math.isnan(feature) and (evaluation_dir / "results.json").exists():
            # nothing scored now: the input-building cost measured last time still stands
            old = json.loads((evaluation_dir / "results.json").read_text())
            feature = old.get("feature_seconds_per_10k", feature)
        note = f"\nRows of {len(kept)} run(s) kept from the previous evaluation (same run id).\n"
        write_atomic(evaluation_dir / "table.md", markdown_table(rows, title) + note)
        write_atomic(evaluation_dir / "table.csv", csv_table(rows))
        write_atomic(
            evaluation_dir / "results.json",
            json.dumps({"rows": [asdict(r) for r in rows], "feature_seconds_per_10k": feature}),
        )
        shutil.rmtree(new_dir, ignore_errors=True)
    ids = {name: read_run(d).run_id for d, name in zip(run_dirs, row_names(run_dirs), strict=True)}
    write_atomic(evaluation_dir / SCORED_RUNS, json.dumps(ids, indent=1))


def method_lines(rows: list[Row], runs: dict[str, TrainResult]) -> list[MethodLine]:
    """Rows grouped by method, classifiers first, in the order they were evaluated.

    ``runs``: each training run by its table name (:func:`pipeline.table1.evaluation.row_names`),
    so two runs of one variant each keep their own sizes, epochs and wall time.
    """
    order: list[str] = []
    for row in rows:
        if row.method not in order:
            order.append(row.method)
    lines = []
    for method in order:
        mine = [r for r in rows if r.method == method]
        split = {r.split: r for r in mine}
        lines.append(
            MethodLine(method, mine[0].kind, split.get("test"), split.get("cf"), runs.get(method))
        )
    return sorted(lines, key=lambda line: line.kind != "classifier")


RECORDS = "runs"  # OUT/runs/<run directory name>/: what a later table needs of each run
CURVE = "curve.json"  # validation macro-F1 per epoch: [[1, f1], [2, f1], ...]


def write_run_record(run: TrainResult, curve, out_dir: str | Path) -> Path:
    """Keep what the table needs of ``run`` in ``OUT/runs/<its directory's name>/``.

    ``run.json`` (training size, epochs, precision, hardware, wall time, run id, data
    version, commit), ``test_metrics.json``, ``config.yaml`` (the resolved training config)
    and ``history.json`` (every epoch's losses and macro-F1) when the run has them, and
    ``curve.json`` (``curve``: its validation macro-F1 per epoch, None when not known). The folder stands in for
    the run directory in a later ``jobs/table1.py --run OUT/runs/NAME
    --reuse-classifiers`` call, once checkpoints and the MLflow store are gone
    (they are never committed): the run's rows are kept by its run id.
    """
    directory = Path(out_dir) / RECORDS / Path(run.run_dir).name
    directory.mkdir(parents=True, exist_ok=True)
    source = Path(run.run_dir)
    if source.resolve() != directory.resolve():
        (directory / "run.json").write_text(json.dumps(asdict(run), indent=1) + "\n")
        # the resolved config and every epoch's figures: a record says how its row was made
        for name in ("test_metrics.json", "config.yaml", "history.json"):
            if (source / name).exists():
                (directory / name).write_bytes((source / name).read_bytes())
    if curve is not None:
        (directory / CURVE).write_text(json.dumps([list(point) for point in curve]) + "\n")
    return directory


def validation_curves(
    runs: list[TrainResult], names: list[str] | None = None
) -> dict[str, list[tuple[int, float]]]:
    """Each run's validation macro-F1 per epoch (epoch 1 = first), by ``names``.

    ``names``: one key per run (default: its variant; give the table's row names where
    a variant repeats). From the run directory's ``curve.json`` when it has one (a run
    record), else from its MLflow run; a run found in neither is left out.
    """
    from mlflow.exceptions import MlflowException
    from mlflow.tracking import MlflowClient

    curves = {}
    for run, name in zip(runs, names or [r.name for r in runs], strict=True):
        recorded = Path(run.run_dir) / CURVE
        if recorded.exists():
            curves[name] = [(int(e), float(f1)) for e, f1 in json.loads(recorded.read_text())]
            continue
        store = run.tracking_uri.removeprefix("sqlite:///")
        if store != run.tracking_uri and not Path(store).exists():
            continue  # asking MLflow would create an empty store there
        try:
            history = macro_f1_history(MlflowClient(run.tracking_uri), run.run_id, "val")
        except MlflowException:
            history = []
        if history:  # else its store is gone (another machine) or no longer holds the run
            curves[name] = history
    return curves


def _percent(value: float | None) -> str:
    return "—" if value is None or math.isnan(value) else f"{100 * value:.1f}"


def table1_markdown(
    problem: str,
    customers: int,
    evaluation_dirs: str | Path | list[str | Path],
    run_dirs: list[str | Path],
    *,
    cvrp_kept: str = "unserved",
    pctsptw_compared: str = "tsptw",
) -> str:
    """Markdown of one problem's Table 1 (see the module docstring).

    ``evaluation_dirs`` may name several evaluations (e.g. the classifiers now and the
    annotator baselines of an earlier run); their rows are joined in order. The
    paper column is the paper's table at :func:`pipeline.table1.paper.paper_size`; where the
    dataset's task is not the paper's (:func:`pipeline.table1.paper.task_difference`, with the
    labels' ``cvrp_kept`` and ``pctsptw_compared`` rules), a line under the title says how.
    """
    if isinstance(evaluation_dirs, (str, Path)):
        evaluation_dirs = [evaluation_dirs]
    from pipeline.table1.evaluation import row_names

    rows = [row for d in evaluation_dirs for row in read_rows(d)]
    names = row_names(run_dirs)
    runs = {name: read_run(d) for d, name in zip(run_dirs, names, strict=True)}
    size = paper_size(problem, customers)
    difference = task_difference(problem, customers, cvrp_kept, pctsptw_compared)
    lines = [
        f"### {problem.upper()}-{customers}: macro-F1 (%) on actual and counterfactual routes",
        "",
        f"Paper column: the paper's {problem.upper()}-{size}. "
        + (f"Not the paper's task: {difference}." if difference else "The paper's task."),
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
                    wall_time(run.train_seconds) if run and run.train_seconds is not None else "—",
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
    if any(EMULATED in note for note in notes):
        lines += ["", BF16_REMARK.strip()]
    fits = {name: fit_of(name, read_history(d)) for d, name in zip(run_dirs, names, strict=True)}
    fit_lines = fit_markdown(
        [fit for fit in fits.values() if fit is not None],
        [name for name, fit in fits.items() if fit is None],
    )
    if fit_lines:
        lines += ["", *fit_lines]
    return "\n".join(lines) + "\n"


def kept_header(path: Path) -> str:
    """The ``<!-- ... -->`` block a user put at the top of an earlier table (how it was made):
    a rewrite of the table keeps it."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        return ""
    if not text.startswith("<!--") or "-->" not in text:
        return ""
    return text[: text.index("-->") + 3] + "\n"


def evaluation_needed(out: str | Path, run_dirs, annotators, reuse_annotators) -> bool:
    """Whether ``OUT/evaluation`` lacks a score the table needs: a run it has not scored
    (same run id), or an annotator row asked for and not taken from ``reuse_annotators``."""
    evaluation = Path(out) / "evaluation"
    if not (evaluation / "results.json").exists():
        return True
    kept = scored_rows(evaluation, run_dirs)
    if any(d not in kept for d in run_dirs):
        return True
    if reuse_annotators:
        return False
    have = {r.method for r in read_rows(evaluation) if r.kind != "classifier"}
    return not set(annotators) <= have


def build_table(
    problem: str,
    customers: int,
    data: str | Path,
    run_dirs: list[str],
    out: str | Path,
    *,
    annotators=(),
    reuse_annotators: str | None = None,
    reuse_classifiers: bool = False,
    baseline_limit: int = 1000,
    limit: int | None = None,
    tracking: str | None = None,
    experiment: str = "rex",
    parent_run_id: str | None = None,
    cvrp_kept: str = "unserved",
    pctsptw_compared: str = "tsptw",
    progress=None,
) -> tuple[str, list[str]]:
    """Score runs and annotators on ``data``'s test and CF splits, then :func:`write_table`.

    Writes ``OUT/evaluation/`` (results.json, table.md, table.csv). With
    ``reuse_classifiers`` the runs ``OUT/evaluation`` scored already (same MLflow run
    id) keep their rows and only the others are scored. ``reuse_annotators`` takes the
    annotator rows of that earlier evaluation instead of labelling again.

    Returns
    -------
    (str, list of str)
        The table's markdown, and the names of runs with no learning curve on record.
    """
    from pipeline.table1.evaluation import evaluate, table_title

    out = Path(out)
    if reuse_annotators:
        read_rows(reuse_annotators)  # fail now, not after the evaluation
    annotators = () if reuse_annotators else tuple(annotators)
    kept = scored_rows(out / "evaluation", run_dirs) if reuse_classifiers else {}
    fresh = [d for d in run_dirs if d not in kept]
    if fresh or annotators or not kept:
        evaluate(
            data,
            fresh,
            out / "evaluation.new",
            annotators=annotators,
            limit=limit,
            baseline_limit=baseline_limit,
            tracking=tracking,
            experiment=experiment,
            parent_run_id=parent_run_id,
            progress=progress,
        )
    merge_evaluation(
        out / "evaluation", out / "evaluation.new", run_dirs, kept, table_title(problem, customers)
    )
    return write_table(
        problem,
        customers,
        run_dirs,
        out,
        reuse_annotators=reuse_annotators,
        cvrp_kept=cvrp_kept,
        pctsptw_compared=pctsptw_compared,
    )


def write_table(
    problem: str,
    customers: int,
    run_dirs: list[str],
    out: str | Path,
    *,
    reuse_annotators: str | None = None,
    cvrp_kept: str = "unserved",
    pctsptw_compared: str = "tsptw",
) -> tuple[str, list[str]]:
    """Write ``OUT/table1.md`` from ``OUT/evaluation`` and the run records; nothing is scored.

    Also ``OUT/runs/<run>/`` for every run (its record), ``OUT/learning_curves.png``
    (``learning_curves_partial.png`` when some runs have no curve on record) and
    ``OUT/fit_curves.png`` (training against validation macro-F1 of the runs whose record
    keeps an epoch history). A
    ``<!-- -->`` note at the top of an existing table is kept. The rows follow
    ``run_dirs``' order.

    Returns
    -------
    (str, list of str)
        The table's markdown, and the names of runs with no learning curve on record.
    """
    from pipeline.table1.evaluation import row_names
    from pipeline.table1.paper import paper_f1
    from rex.figures import plot_fit_curves, plot_learning_curves

    out = Path(out)
    reused = [reuse_annotators] if reuse_annotators else []
    table = table1_markdown(
        problem,
        customers,
        [out / "evaluation", *reused],
        run_dirs,
        cvrp_kept=cvrp_kept,
        pctsptw_compared=pctsptw_compared,
    )
    write_atomic(out / "table1.md", kept_header(out / "table1.md") + table)
    runs = [read_run(d) for d in run_dirs]
    names = row_names(run_dirs)  # the table's: a repeated variant names its directory
    curves = validation_curves(runs, names)
    for run, name in zip(runs, names, strict=True):
        write_run_record(run, curves.get(name), out)
    missing = [name for name in names if name not in curves]
    if runs and len(missing) < len(runs):
        reference = {
            name: paper
            for r, name in zip(runs, names, strict=True)
            if (paper := paper_f1(problem, customers, r.name)) is not None
        }
        # a figure without some runs must not replace the one that had them
        figure = out / ("learning_curves_partial.png" if missing else "learning_curves.png")
        plot_learning_curves(
            curves,
            figure,
            reference=reference,
            title=f"{problem.upper()}-{customers}: validation macro-F1",
        )
    histories = {
        name: points
        for d, name in zip(run_dirs, names, strict=True)
        if (points := fit_points(read_history(d)))
    }
    if histories:
        plot_fit_curves(
            histories,
            out / "fit_curves.png",
            title=f"{problem.upper()}-{customers}: training (dashed) against validation macro-F1",
        )
    return table, missing
