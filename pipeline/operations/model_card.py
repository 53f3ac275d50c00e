"""The model card of a shipped classifier: what it is, how it was made, what it scores.

The card is a pure function of the folder's ``model.json``
(:class:`~pipeline.operations.shipping.ShippedModel`), so anyone can rebuild it and a card
never says what the record does not. :func:`training_summary` takes from a finished run's
record what the card needs beyond the recipe (precision, hardware, time, per-class F1,
training against validation), once, when the model is shipped.
"""

from __future__ import annotations

import json
from pathlib import Path

from pipeline.table1.fit import fit_of
from pipeline.table1.paper import paper_f1, task_difference
from pipeline.training.run_record import read_history, read_run
from rex.wall_time import wall_time


def training_summary(run_dir) -> dict:
    """What a finished run's record says of its training, for ``model.json``'s ``training``.

    Keys: ``precision``, ``hardware``, ``train_seconds``, ``per_class_f1`` (test split, from
    ``test_metrics.json``) and, where the run keeps ``history.json``, ``kept_epoch``,
    ``train_macro_f1`` and ``val_macro_f1`` at it. A figure the record lacks is left out.
    """
    run = read_run(run_dir)
    summary = {
        "precision": run.precision,
        "hardware": run.hardware,
        "train_seconds": run.train_seconds,
    }
    metrics = Path(run_dir) / "test_metrics.json"
    if metrics.exists():
        summary["per_class_f1"] = json.loads(metrics.read_text()).get("per_class_f1")
    fit = fit_of(run.name, read_history(run_dir))
    if fit is not None:
        summary |= {
            "kept_epoch": fit.kept_epoch,
            "train_macro_f1": fit.train_macro_f1,
            "val_macro_f1": fit.val_macro_f1,
        }
    return {key: value for key, value in summary.items() if value is not None}


def _percent(value: float) -> str:
    return f"{100 * value:.1f} %"


def _label_rule(data: dict) -> str:
    rules = []
    if data.get("cvrp_kept", "unserved") != "unserved":
        rules.append(f"CVRP kept set `{data['cvrp_kept']}` (the reference code's)")
    if data.get("pctsptw_compared", "tsptw") != "tsptw":
        rules.append(f"PCTSPTW compared with `{data['pctsptw_compared']}` (the reference code's)")
    return ", ".join(rules) or "rex's default"


def _options(options: dict) -> str:
    return ", ".join(f"{key} {value}" for key, value in options.items()) or "defaults"


def _recipe_lines(recipe: dict) -> list[str]:
    model, loss = recipe.get("model", {}), recipe.get("loss", {})
    optim, trainer = recipe.get("optim", {}), recipe.get("trainer", {})
    data = recipe.get("data", {})
    if not model:
        return ["- Recipe: not recorded (the run kept no resolved config)."]
    decoder = "causal" if model.get("decoder_causal", True) else "whole-route (not the paper's)"
    schedule = optim.get("schedule", "constant")
    if schedule == "plateau":
        schedule = (
            f"x{optim.get('plateau_factor')} after {optim.get('plateau_patience')} epoch(s) "
            f"without a {100 * optim.get('plateau_threshold', 0):.1f} pp gain, down to "
            f"{optim.get('min_lr')}"
        )
    return [
        f"- Model: node encoder `{model.get('node_encoder')}`, decoder `{model.get('decoder')}` "
        f"({decoder}), hidden {model.get('hidden')}, {model.get('heads')} heads, "
        f"{model.get('layers')} layers, dropout {model.get('dropout')}, positional encoding "
        f"`{model.get('positional_encoding')}`.",
        f"- Loss: `{loss.get('name')}`"
        + (f", label smoothing {loss['label_smoothing']}" if loss.get("label_smoothing") else "")
        + ".",
        f"- Optimiser: Adam, learning rate {optim.get('lr')}, batch {optim.get('batch_size')}, "
        f"weight decay {optim.get('weight_decay', 0.0)}; schedule: {schedule}.",
        f"- Stopping: at most {trainer.get('max_epochs')} epochs, early stop after "
        f"{trainer.get('early_stop_patience')} without a "
        f"{100 * (trainer.get('early_stop_min_delta') or 0):.1f} pp gain in validation macro-F1; "
        f"precision `{trainer.get('precision')}`, augmentation `{data.get('augment', 'none')}`, "
        f"seed {recipe.get('seed')}.",
    ]


def model_card(record) -> str:
    """The shipped model's README (markdown) from its ``model.json`` record.

    Parameters
    ----------
    record : ShippedModel
        What the folder's ``model.json`` holds.
    """
    data, training = record.dataset, record.training or {}
    variant = record.name.rsplit("/", 1)[-1]
    paper = paper_f1(record.problem, record.customers, variant)
    difference = task_difference(
        record.problem,
        record.customers,
        data.get("cvrp_kept", "unserved"),
        data.get("pctsptw_compared", "tsptw"),
    )
    splits = data.get("splits", {})
    solver = data.get("route_solver", {})
    shards = ", ".join(f"`{k}` {100 * v:.2f} %" for k, v in record.shard_macro_f1.items())
    lines = [
        f"# {record.name}",
        "",
        f"RouteExplainer's edge classifier (`{variant}`) for {record.problem.upper()} with "
        f"{record.customers} customers: it labels every edge of a route with the intention "
        f"behind it, as the annotator that made its training labels would. Weights in "
        f"{record.weights}.",
        "",
        "## Use",
        "",
        "```python",
        "from rex.model import load_classifier",
        "",
        f'model = load_classifier("{record.name}")',
        "```",
        "",
        f"`rex explain --classifier {record.name} ...` explains with it. It was trained on "
        f"routes of {record.customers} customers: on larger routes `rex explain` says so, and "
        "its figures there are those of the sizes table (`results/table1/README.md`), not "
        "the ones below.",
        "",
        "## Evaluation",
        "",
        "| | this model | the paper |",
        "|---|---|---|",
        f"| test macro-F1, actual routes (whole split, shipped weights) | "
        f"{100 * record.test_macro_f1:.2f} % | "
        + ("—" if paper is None else f"{paper:.1f} %")
        + " |",
    ]
    for name, f1 in (training.get("per_class_f1") or {}).items():
        lines.append(f"| F1 of `{name}` (test, the weights as trained) | {_percent(f1)} | — |")
    lines += [
        "",
        f"First test shards, as `jobs/check_model.py` recomputes them: {shards or 'none recorded'}.",
    ]
    if difference:
        lines += ["", f"Not the paper's task: {difference}."]
    lines += [
        "",
        "## Training data",
        "",
        f"- {splits.get('train', '?')} training, {splits.get('val', '?')} validation and "
        f"{splits.get('test', '?')} test instances (seed {data.get('seed')})"
        + (
            f"; the model saw the first {record.train_routes}"
            if record.train_routes and record.train_routes != splits.get("train")
            else ""
        )
        + ".",
        f"- Routes by `{solver.get('name')}` ({_options(solver.get('options', {}))}); labels by "
        f"`{data.get('annotator')}` ({_options(data.get('annotator_options', {}))}), audited "
        f"against `{data.get('audit', {}).get('annotator')}` labels; label rule: "
        f"{_label_rule(data)}.",
        f"- Data version {record.data_version}: `python jobs/make_dataset.py` on the config in "
        "`model.json` makes these shards again (the check names any shard a machine makes "
        "differently).",
        "",
        "## Training",
        "",
        *_recipe_lines(record.recipe),
        f"- Ran {record.epochs} epochs"
        + (
            f"; the kept checkpoint (epoch {training['kept_epoch']}) scored "
            f"{_percent(training['train_macro_f1'])} training macro-F1 (running, train mode) "
            f"against {_percent(training['val_macro_f1'])} validation"
            if training.get("train_macro_f1") is not None
            else ""
        )
        + (
            f"; {wall_time(training['train_seconds'])} of training"
            if training.get("train_seconds")
            else ""
        )
        + (f" on {training['hardware']}" if training.get("hardware") else "")
        + f". Run `{record.run_id}`.",
        "",
        "## Check",
        "",
        f"`python jobs/check_model.py --model {record.name} --shards 2` regenerates the first "
        "test shards from the dataset config and compares their figures with the ones above "
        "(`--all`: the whole test split, within 0.05 pp).",
        "",
    ]
    return "\n".join(lines)
