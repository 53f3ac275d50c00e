"""Training against validation figures of each run, read from its history.json."""

from __future__ import annotations

import json
from dataclasses import asdict

import pytest

from pipeline.table1.evaluation import Row
from pipeline.table1.fit import Fit, fit_markdown, fit_of, fit_points


def epoch(n, train_f1, val_f1, train_loss, val_loss):
    """One history.json row."""
    return {
        "epoch": n, "train_loss": train_loss, "train_macro_f1": train_f1, "val_loss": val_loss,
        "val_macro_f1": val_f1, "lr": 1e-3, "seconds": 10.0,
    }  # fmt: skip


HISTORY = {
    "max_epochs": 100,
    # rows out of order: a resumed epoch is appended after the ones it replaced
    "epochs": [
        epoch(1, 0.80, 0.85, 0.40, 0.30),
        epoch(3, 0.93, 0.90, 0.20, 0.22),
        epoch(2, 0.90, 0.88, 0.25, 0.20),
        epoch(4, 0.95, 0.90, 0.15, 0.25),
    ],
}


def test_the_kept_epoch_is_the_first_of_highest_validation_macro_f1():
    """Epochs 3 and 4 tie at 90 %: the checkpoint moved only at epoch 3, so 3 is kept."""
    fit = fit_of("ec_ce", HISTORY)
    assert (fit.epochs, fit.kept_epoch) == (4, 3)
    assert (fit.train_macro_f1, fit.val_macro_f1) == (0.93, 0.90)
    assert fit.gap_pp == pytest.approx(3.0)


def test_the_losses_after_the_lowest_validation_loss_are_kept():
    """Validation loss is lowest at epoch 2; training loss then fell from 0.25 to 0.15."""
    fit = fit_of("ec_ce", HISTORY)
    assert (fit.lowest_val_loss_epoch, fit.lowest_val_loss, fit.last_val_loss) == (2, 0.20, 0.25)
    assert (fit.train_loss_then, fit.last_train_loss) == (0.25, 0.15)


@pytest.mark.parametrize("history", [None, {}, {"epochs": []}, {"epochs": [{"epoch": 1}]}])
def test_a_run_without_a_validated_epoch_has_no_fit(history):
    """No history, or no epoch with a validation figure, gives None (not a row of zeros)."""
    assert fit_of("ec_ce", history) is None
    assert fit_points(history) == []


def test_a_history_without_training_figures_has_no_gap():
    """An epoch whose training macro-F1 was not logged leaves the gap unknown."""
    fit = fit_of("ec_ce", {"epochs": [{"epoch": 1, "val_macro_f1": 0.9, "val_loss": 0.2}]})
    assert fit.gap_pp is None
    line = fit_markdown([fit], [])[-1]
    assert line.startswith("| ec_ce | 1 | 1 | — | 90.0 | — | 0.2000 (1) |")


def test_the_fit_points_are_sorted_by_epoch():
    """The figure's points follow the epochs, whatever order the rows were written in."""
    assert fit_points(HISTORY) == [
        (1, 0.80, 0.85), (2, 0.90, 0.88), (3, 0.93, 0.90), (4, 0.95, 0.90)
    ]  # fmt: skip


def test_the_markdown_names_the_runs_without_a_history():
    """One row per fit, then the runs whose record keeps no history; nothing without fits."""
    fit = Fit("ec_ce", 4, 3, 0.93, 0.90, 2, 0.20, 0.25, 0.25, 0.15)
    lines = fit_markdown([fit], ["ec_scbce", "ec_cbce"])
    row = next(line for line in lines if line.startswith("| ec_ce "))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells == ["ec_ce", "4", "3", "93.0", "90.0", "+3.0", "0.2000 (2)", "0.2500",
                     "0.2500 -> 0.1500"]  # fmt: skip
    assert lines[-1].endswith(": ec_scbce, ec_cbce.")
    assert fit_markdown([], ["ec_ce"]) == []


def run_dir(path, name, history=None):
    """A finished TSPTW-20 run directory, with ``history`` as its history.json."""
    path.mkdir()
    record = {
        "run_dir": str(path), "run_id": name, "tracking_uri": "u", "experiment": "e",
        "problem": "tsptw", "customers": 20, "name": name, "best_checkpoint": "b",
        "classifier": "c", "val_macro_f1": 0.9, "test_macro_f1": 0.9,
        "registered_model": "m", "model_version": "1", "train_routes_per_second": 1.0,
        "peak_rss_mb": 1.0, "epochs": 4,
    }  # fmt: skip
    (path / "run.json").write_text(json.dumps(record))
    if history is not None:
        (path / "history.json").write_text(json.dumps(history))
    return path


def evaluation_of(tmp_path, names):
    """An evaluation folder scoring each of ``names`` at 90 % on the test split."""
    evaluation = tmp_path / "evaluation"
    evaluation.mkdir()
    rows = [Row(name, "classifier", "test", 0.9, 1.0, 100) for name in names]
    (evaluation / "results.json").write_text(json.dumps({"rows": [asdict(r) for r in rows]}))
    return evaluation


def test_table1_prints_the_fit_of_each_run_with_a_history(tmp_path):
    """The table gains the fit rows of the runs with a history and names the others."""
    pytest.importorskip("torch")
    from pipeline.table1.table import table1_markdown

    runs = [run_dir(tmp_path / "a", "ec_ce", HISTORY), run_dir(tmp_path / "b", "ec_scbce")]
    table = table1_markdown("tsptw", 20, evaluation_of(tmp_path, ["ec_ce", "ec_scbce"]), runs)
    assert "| ec_ce | 4 | 3 | 93.0 | 90.0 | +3.0 |" in table
    assert table.rstrip().endswith(
        "No epoch history on record (trained before records kept one): ec_scbce."
    )


def test_a_table_without_any_history_has_no_fit_section_nor_figure(tmp_path):
    """Records made before histories were kept change nothing: no section, no figure."""
    pytest.importorskip("torch")
    from pipeline.table1.table import write_table

    out = tmp_path / "out"
    out.mkdir()
    evaluation_of(out, ["ec_ce"])
    table, _ = write_table("tsptw", 20, [str(run_dir(tmp_path / "a", "ec_ce"))], out)
    assert "Training against validation" not in table
    assert not (out / "fit_curves.png").exists()

    history_run = run_dir(tmp_path / "b", "ec_ce", HISTORY)
    table, _ = write_table("tsptw", 20, [str(history_run)], out)
    assert "Training against validation" in table
    assert (out / "fit_curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / "runs" / "b" / "history.json").read_text()) == HISTORY
