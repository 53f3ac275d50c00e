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

from pipeline.tracking import tracking_uri
from rex.errors import RexError


def _img(data: bytes, alt: str) -> str:
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{base64.b64encode(data).decode()}">'


def _curves(client, run) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3))
    for key, ax in (
        ("train_loss_epoch", left),
        ("val_loss", left),
        ("val_macro_f1", right),
        ("train_macro_f1", right),
    ):
        history = client.get_metric_history(run.info.run_id, key)
        if history:
            ax.plot([m.step for m in history], [m.value for m in history], marker="o", label=key)
    left.set_title("loss")
    right.set_title("macro-F1")
    for ax in (left, right):
        ax.set_xlabel("step")
        ax.legend(fontsize=7)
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


def _table(rows: list[dict]) -> str:
    splits = [s for s in ("test", "cf") if any(r["split"] == s for r in rows)]
    names = {"test": "actual", "cf": "counterfactual"}
    head = "".join(
        f"<th>{names[s]} macro-F1 (%)</th><th>{names[s]} s / 10K routes</th>" for s in splits
    )
    body = []
    for method in dict.fromkeys(r["method"] for r in rows):
        cells = []
        for split in splits:
            found = [r for r in rows if r["method"] == method and r["split"] == split]
            ok = found and found[0]["macro_f1"] == found[0]["macro_f1"]  # not NaN
            cells += (
                [f"{100 * found[0]['macro_f1']:.1f}", f"{found[0]['seconds_per_10k']:.2f}"]
                if ok
                else ["—", "—"]
            )
        kind = next(r["kind"] for r in rows if r["method"] == method)
        body.append(
            f'<tr class="{kind}"><td>{html.escape(method)}</td>'
            + "".join(f"<td>{c}</td>" for c in cells)
            + "</tr>"
        )
    return f"<table><tr><th>method</th>{head}</tr>{''.join(body)}</table>"


def build_report(experiment: str, out: str | os.PathLike, tracking: str | None = None) -> Path:
    """Write ``out/index.html`` for ``experiment``; returns its path."""
    from mlflow.tracking import MlflowClient

    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    uri = tracking_uri(tracking, create=False)  # a report never creates a store
    client = MlflowClient(uri)
    found = client.get_experiment_by_name(experiment)
    if found is None:
        names = [e.name for e in client.search_experiments()]
        raise RexError(f"no MLflow experiment {experiment!r} in {uri}; experiments: {names}")
    runs = client.search_runs([found.experiment_id], order_by=["attributes.start_time ASC"])
    evaluations = [r for r in runs if r.data.tags.get("kind") == "evaluation"]
    trainings = [r for r in runs if "model.hidden" in r.data.params]
    parts = [
        f"<h1>rex experiment {html.escape(experiment)}</h1>",
        f"<p>{len(trainings)} training runs, {len(evaluations)} evaluation runs; store "
        f"<code>{html.escape(uri)}</code></p>",
        "<h2>Table 1: macro-F1 and time per 10K routes</h2>",
    ]
    if not evaluations:
        parts.append("<p>No evaluation run yet (<code>jobs/evaluate.py</code>).</p>")
    for run in evaluations:
        data = _artifact(uri, run.info.run_id, "results.json")
        if data is None:
            continue
        rows = json.loads(data)["rows"]
        parts.append(f"<h3>{html.escape(run.info.run_name or run.info.run_id)}</h3>{_table(rows)}")
    parts.append("<h2>Training runs</h2>")
    datasets = {}
    for run in trainings:
        p, m = run.data.params, run.data.metrics
        parts.append(
            f"<h3>{html.escape(run.info.run_name or run.info.run_id)}</h3>"
            f"<p>loss {html.escape(p.get('loss.name', '?'))}, node encoder "
            f"{html.escape(p.get('model.node_encoder', '?'))}, decoder "
            f"{html.escape(p.get('model.decoder', '?'))}, {html.escape(p.get('parameters', '?'))} "
            f"parameters; val macro-F1 {100 * m.get('val_macro_f1', float('nan')):.1f} %, test "
            f"{100 * m.get('test_macro_f1', float('nan')):.1f} %, "
            f"{m.get('train_routes_per_second', float('nan')):.0f} routes/s</p>"
        )
        parts.append(_img(_curves(client, run), "training curves"))
        for name, alt in (("figures/confusion_test.png", "sequential confusion"),
                          ("figures/class_ratio_train.png", "class ratio per step")):  # fmt: skip
            data = _artifact(uri, run.info.run_id, name)
            if data is not None:
                parts.append(_img(data, alt))
        if p.get("data"):
            datasets[p["data"]] = Path(p["data"]) / "README.md"
    parts.append("<h2>Dataset cards</h2>")
    for source, card in datasets.items():
        text = card.read_text() if card.exists() else "(card not found on this machine)"
        parts.append(f"<h3>{html.escape(source)}</h3><pre>{html.escape(text)}</pre>")
    style = (
        "body{font-family:system-ui,sans-serif;margin:24px;max-width:1100px}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px}"
        "tr.annotator td{color:#555}img{max-width:100%;display:block;margin:6px 0}"
        "pre{background:#f6f6f6;padding:8px;overflow:auto;font-size:12px}"
    )
    page = (
        f'<!doctype html><html lang="en"><head><meta charset="utf-8"><title>rex {html.escape(experiment)}'
        f"</title><style>{style}</style></head><body>{''.join(parts)}</body></html>"
    )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    target = out / "index.html"
    tmp = out / ".index.html.tmp"
    tmp.write_text(page)
    os.replace(tmp, target)
    return target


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
