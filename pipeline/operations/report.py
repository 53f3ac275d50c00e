"""``rex report``: one self-contained HTML page of an MLflow experiment.

It shows the Table-1 comparison (every evaluation run: macro-F1 and time per
10K routes of each classifier variant and annotator, actual and CF test
sets), the training curves of every training run, their class-ratio and
sequential-confusion figures, and the cards of the datasets they used.
Images are embedded, so the page opens anywhere without a server.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
from pathlib import Path

from pipeline.operations.markdown_html import markdown_to_html
from pipeline.operations.tracking import (
    check_tracking,
    last_macro_f1_pct,
    macro_f1_history,
    tracking_uri,
)
from pipeline.table1.notes import merge_notes
from pipeline.table1.paper import LABELS_NOTE, paper_f1
from rex.atomic import write_atomic
from rex.errors import RexError


def _img(data: bytes, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{base64.b64encode(data).decode()}">'


def _loss_points(client, run_id: str, stage: str) -> list[tuple[int, float]]:
    key = "train_loss_epoch" if stage == "train" else "val_loss"
    return [(i + 1, m.value) for i, m in enumerate(client.get_metric_history(run_id, key))]


def _f1_points(client, run_id: str, stage: str) -> list[tuple[int, float]]:
    return [(epoch, 100 * f1) for epoch, f1 in macro_f1_history(client, run_id, stage)]


#: the two training-curve panels: (title, axis label, the points of one stage)
CURVES = (("loss", "loss", _loss_points), ("macro-F1", "macro-F1 (%)", _f1_points))
STAGES = (("train", "train"), ("val", "validation"))


def _curves(client, run) -> bytes:
    """Loss and macro-F1 (in %) per epoch, train and validation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(1, 2, figsize=(9, 3))
    for ax, (title, label, points_of) in zip(axes, CURVES, strict=True):
        for stage, name in STAGES:
            points = points_of(client, run.info.run_id, stage)
            if points:
                ax.plot(*zip(*points, strict=True), marker="o", label=name)
        ax.set_title(title)
        ax.set_xlabel("epoch")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    return buffer.getvalue()


def _artifact(uri: str, run_id: str, path: str) -> bytes | None:
    from mlflow.artifacts import download_artifacts
    from mlflow.exceptions import MlflowException

    try:
        local = download_artifacts(run_id=run_id, artifact_path=path, tracking_uri=uri)
    except (MlflowException, OSError):
        return None
    return Path(local).read_bytes()


COLUMNS = {
    "test": "actual",
    "cf": "counterfactual",
    "cf_visits_all": "CF visiting all",
    "cf_skips": "CF skipping customers",
}


def _table(rows: list[dict], problem: str | None, customers: int | None, truth: str | None) -> str:
    """Table 1 of one evaluation run, with the paper's actual-route column and n per split."""
    splits = [s for s in COLUMNS if any(r["split"] == s for r in rows)]
    head = "".join(
        f"<th>{COLUMNS[s]} macro-F1 (%)</th><th>{COLUMNS[s]} s / 10K routes</th>" for s in splits
    )
    body = []
    for method in dict.fromkeys(r["method"] for r in rows):
        cells, notes = [], []
        for split in splits:
            found = [r for r in rows if r["method"] == method and r["split"] == split]
            ok = found and found[0]["macro_f1"] == found[0]["macro_f1"]  # not NaN
            cells += (
                [
                    f"{100 * found[0]['macro_f1']:.1f} <small>(n = {found[0]['routes']})</small>",
                    f"{found[0]['seconds_per_10k']:.2f}",
                ]
                if ok
                else ["—", "—"]
            )
            notes += [r["note"] for r in found if r.get("note")]
        paper = paper_f1(problem, customers, method) if problem else None
        if method == truth and LABELS_NOTE not in notes:
            notes.insert(0, LABELS_NOTE)
        kind = next(r["kind"] for r in rows if r["method"] == method)
        body.append(
            f'<tr class="{kind}"><td>{html.escape(method)}</td>'
            + "".join(f"<td>{c}</td>" for c in cells)
            + f"<td>{'—' if paper is None else f'{paper:.1f}'}</td>"
            + f"<td>{html.escape(merge_notes(notes))}</td></tr>"
        )
    return (
        f"<table><tr><th>method</th>{head}<th>paper, actual (%)</th><th>notes</th></tr>"
        f"{''.join(body)}</table><p><small>n: vehicle routes scored. Every row is scored "
        "against the dataset's labels, so the annotator that made them is the ground truth."
        + (PCTSPTW_LABELS if problem == "pctsptw" else "")
        + "</small></p>"
    )


#: what the PCTSPTW table adds to its caption (only there: no other problem has two rules)
PCTSPTW_LABELS = " The paper's PCTSPTW labels compare with a PCTSP, rex's with a TSPTW."


def _plural(count: int, word: str) -> str:
    return f"{count} {word}{'' if count == 1 else 's'}"


def build_report(experiment: str, out: str | os.PathLike, tracking: str | None = None) -> Path:
    """Write ``out/index.html`` for ``experiment``; returns its path."""
    from mlflow.tracking import MlflowClient

    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    uri = tracking_uri(tracking, create=False)  # a report never creates a store
    check_tracking(uri)  # in seconds, not after MLflow's retries
    client = MlflowClient(uri)
    found = client.get_experiment_by_name(experiment)
    if found is None:
        names = [e.name for e in client.search_experiments()]
        raise RexError(f"no MLflow experiment {experiment!r} in {uri}; experiments: {names}")
    runs = client.search_runs([found.experiment_id], order_by=["attributes.start_time ASC"])
    evaluations = [r for r in runs if r.data.tags.get("kind") == "evaluation"]
    trainings = [r for r in runs if "model.hidden" in r.data.params]
    parts = [
        f"<h1>rex report: experiment {html.escape(experiment)}</h1>",
        f"<p>{_plural(len(trainings), 'training run')}, "
        f"{_plural(len(evaluations), 'evaluation run')}; store <code>{html.escape(uri)}</code></p>",
        "<h2>Table 1: macro-F1 and time per 10K routes</h2>",
    ]
    if not evaluations:
        parts.append("<p>No evaluation run yet (<code>jobs/evaluate.py</code>).</p>")
    for run in evaluations:
        data = _artifact(uri, run.info.run_id, "results.json")
        if data is None:
            continue
        rows = json.loads(data)["rows"]
        tags = run.data.tags
        customers = int(tags["customers"]) if tags.get("customers", "").isdigit() else None
        table = _table(rows, tags.get("problem"), customers, tags.get("labels_by"))
        parts.append(f"<h3>{html.escape(run.info.run_name or run.info.run_id)}</h3>{table}")
    parts.append("<h2>Training runs</h2>")
    datasets = {}
    for run in trainings:
        p, m = run.data.params, run.data.metrics
        parts.append(
            f"<h3>{html.escape(run.info.run_name or run.info.run_id)}</h3>"
            f"<p>loss {html.escape(p.get('loss.name', '?'))}, node encoder "
            f"{html.escape(p.get('model.node_encoder', '?'))}, decoder "
            f"{html.escape(p.get('model.decoder', '?'))}, {html.escape(p.get('parameters', '?'))} "
            f"parameters; val macro-F1 {last_macro_f1_pct(m, 'val'):.1f} %, test "
            f"{last_macro_f1_pct(m, 'test'):.1f} %, "
            f"{m.get('train_routes_per_second', float('nan')):.0f} routes/s</p>"
        )
        parts.append(
            f"<figure>{_img(_curves(client, run), 'training curves')}<figcaption>Loss and "
            "macro-F1 per epoch, on the training and validation splits</figcaption></figure>"
        )
        card = Path(p["data"]) / "README.md" if p.get("data") else None
        routes = int(m["test_routes"]) if "test_routes" in m else None
        figures = (
            (
                "figures/confusion_test.png",
                "sequential confusion",
                "Predicted against true class per step, test split"
                + (f" (n = {routes} routes)" if routes else ""),
            ),
            # the dataset card below shows this figure; a run whose card is not on this
            # machine shows its own copy instead
            *(
                ()
                if card is not None and card.exists()
                else (
                    (
                        "figures/class_ratio_train.png",
                        "class ratio per step",
                        "Class share per step, train split",
                    ),
                )
            ),
        )
        for name, alt, caption in figures:
            data = _artifact(uri, run.info.run_id, name)
            if data is not None:
                parts.append(
                    f"<figure>{_img(data, alt)}<figcaption>{caption}</figcaption></figure>"
                )
        if card is not None:
            datasets[p["data"]] = card
    parts.append("<h2>Dataset cards</h2>")
    for source, card in datasets.items():
        body = (
            markdown_to_html(card.read_text(), card.parent)
            if card.exists()
            else "<p>(card not found on this machine)</p>"
        )
        parts.append(f'<h3>{html.escape(source)}</h3><div class="card">{body}</div>')
    style = (
        "body{font-family:system-ui,sans-serif;margin:24px;max-width:1100px}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px}"
        "tr.annotator td{color:#555}img{max-width:100%;display:block;margin:6px 0}"
        "pre{background:#f6f6f6;padding:8px;overflow:auto;font-size:12px}"
        "figure{margin:8px 0}figcaption{font-size:12px;color:#555}"
        ".card{border:1px solid #ddd;border-radius:6px;padding:4px 12px}"
    )
    page = (
        f'<!doctype html><html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>rex report: {html.escape(experiment)}</title><style>{style}</style></head><body>{''.join(parts)}</body></html>"
    )
    return write_atomic(Path(out) / "index.html", page)


def register(subparsers) -> None:
    """Add ``rex report`` to the ``rex`` parser."""
    report = subparsers.add_parser("report", help="HTML report of an MLflow experiment")
    report.add_argument("--experiment", default="rex")
    report.add_argument("--out", default="report")
    report.add_argument("--tracking", help="MLflow tracking URI (default: local store)")
    report.set_defaults(handler=_run)


def _run(args) -> dict:
    path = build_report(args.experiment, args.out, args.tracking)
    return {"report": str(path)}
