"""Table 1 per problem: evaluation rows beside the paper's, with each run's training record."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import pytest

pytest.importorskip("torch")

from jobs.table1 import main as table1_main
from pipeline.table1.evaluation import Row
from pipeline.table1.table import method_lines, table1_markdown
from tests.conftest import trains
from tests.pipeline.conftest import train_tiny


def test_rows_are_grouped_by_method_with_classifiers_first():
    """Table rows group a method's splits, classifiers before annotators."""
    rows = [
        Row("lkh", "annotator", "test", 1.0, 60.0, 200),
        Row("ec_ce", "classifier", "test", 0.95, 1.0, 1000),
        Row("ec_ce", "classifier", "cf", 0.9, 1.0, 1000),
    ]
    lines = method_lines(rows, {})
    assert [line.method for line in lines] == ["ec_ce", "lkh"]
    assert lines[0].counterfactual.macro_f1 == 0.9 and lines[1].counterfactual is None


def write_run_json(run: Path, name: str, **record) -> Path:
    """Run directory ``run``: variant ``name`` on TSPTW-20, 31 epochs on 128K, then ``record``."""
    run.mkdir()
    record = {
        "run_dir": str(run), "run_id": "r", "tracking_uri": "u", "experiment": "e",
        "problem": "tsptw", "customers": 20, "name": name, "best_checkpoint": "b",
        "classifier": "c", "val_macro_f1": 0.95, "test_macro_f1": 0.95,
        "registered_model": "m", "model_version": "1", "train_routes_per_second": 700.0,
        "peak_rss_mb": 1.0, "epochs": 31, "train_routes": 128000, **record,
    }  # fmt: skip
    (run / "run.json").write_text(json.dumps(record))
    return run


def scores_of(table: str) -> str:
    """The scores part of a table1.md, without the training-against-validation rows under it."""
    return table.split("Training against validation")[0]


def table_of_one_run(tmp_path, name: str, note: str, **record) -> tuple[list[str], str]:
    """(cells of its row, whole table) for one TSPTW-20 classifier at 95.0 % with ``record``."""
    evaluation = tmp_path / "evaluation"
    evaluation.mkdir()
    rows = [Row(name, "classifier", "test", 0.95, 1.25, 1000, note)]
    (evaluation / "results.json").write_text(json.dumps({"rows": [asdict(r) for r in rows]}))
    run = write_run_json(tmp_path / "run", name, **record)
    table = table1_markdown("tsptw", 20, evaluation, [run])
    line = next(t for t in table.splitlines() if t.startswith(f"| {name} "))
    return [c.strip() for c in line.strip("|").split("|")], table


def test_the_table_puts_each_run_beside_the_paper(tmp_path):
    """TSPTW-20 ec_ce at 95.0 % is +0.5 pp on the paper's 94.5; the run's record fills its row."""
    cells, table = table_of_one_run(
        tmp_path,
        "ec_ce",
        "timed on 1000 warm routes",
        precision="32-true",
        hardware="CPU X, 1 torch thread(s) of 2 cores",
        train_seconds=7200.0,
    )
    assert cells[1:5] == ["95.0", "94.5", "+0.5", "—"]
    assert cells[7:] == ["128,000", "31", "32-true", "2.0 h", "CPU X, 1 torch thread(s) of 2 cores"]
    assert "timed on 1000 warm routes" in table


def test_two_runs_of_one_variant_keep_their_own_records(tmp_path):
    """ec_ce on 16K and on 128K: each row has its own size and epochs, both beside the paper."""
    evaluation = tmp_path / "evaluation"
    evaluation.mkdir()
    runs = [
        write_run_json(tmp_path / directory, "ec_ce", run_id=directory, epochs=epochs,
                       train_routes=routes)
        for directory, routes, epochs in (("small", 16000, 12), ("large", 128000, 31))
    ]  # fmt: skip
    rows = [
        Row("ec_ce (small)", "classifier", "test", 0.90, 1.0, 1000),
        Row("ec_ce (large)", "classifier", "test", 0.95, 1.0, 1000),
    ]
    (evaluation / "results.json").write_text(json.dumps({"rows": [asdict(r) for r in rows]}))
    table = table1_markdown("tsptw", 20, evaluation, runs)
    cells = {
        line.split("|")[1].strip(): [c.strip() for c in line.strip("|").split("|")]
        for line in table.splitlines()
        if line.startswith("| ec_ce ")
    }
    assert cells["ec_ce (small)"][1:3] == ["90.0", "94.5"]
    assert cells["ec_ce (small)"][7:9] == ["16,000", "12"]
    assert cells["ec_ce (large)"][7:9] == ["128,000", "31"]


def test_the_table_says_when_the_task_is_not_the_papers(tmp_path):
    """rex's 20-customer TSPTW is named as one customer more than the paper's TSPTW-20."""
    _, table = table_of_one_run(tmp_path, "ec_ce", "")
    assert "Paper column: the paper's TSPTW-20. Not the paper's task:" in table
    assert "19 customers and the depot" in table


@pytest.mark.parametrize("emulated", [True, False])
def test_rows_timed_with_emulated_bf16_are_explained_under_the_table(tmp_path, emulated):
    """The mark travels with the row from the machine that timed it, not the one writing."""
    from pipeline.table1.evaluation import BF16_REMARK

    note = "timed on 1000 warm routes; bf16 53.33 s / 10K" + (" (emulated)" if emulated else "")
    _, table = table_of_one_run(tmp_path, "ec_ce", note)
    assert (BF16_REMARK.strip() in table) is emulated


def test_an_augmented_variant_is_set_beside_the_paper_variant_it_trains(tmp_path):
    """ec_ce+dihedral at 95.0 % is compared with the paper's ec_ce and says how it trained."""
    cells, _ = table_of_one_run(tmp_path, "ec_ce+dihedral", "", augment="dihedral")
    assert cells[1:4] == ["95.0", "94.5", "+0.5"]
    assert cells[7] == "128,000 x8 dihedral"


@pytest.fixture(scope="module")
def trained_tiny(tiny_dataset, tmp_path_factory):
    """EC_ce trained for 2 epochs on the tiny dataset, tracked in its own SQLite store."""
    return train_tiny(tiny_dataset, tmp_path_factory.mktemp("table1"), epochs=2, name="ec_ce")


@trains
def test_the_job_evaluates_a_real_run_and_writes_its_table(tiny_dataset, trained_tiny, tmp_path):
    """jobs/table1.py scores a trained run and the annotators named, and writes the table."""
    result, uri = trained_tiny, trained_tiny.tracking_uri
    code = table1_main(
        ["--data", str(tiny_dataset), "--run", result.run_dir, "--out", str(tmp_path / "t1"),
         "--annotators", "lkh", "baseline_limit=4", f"tracking={uri}"]
    )  # fmt: skip
    assert code == 0
    table = (tmp_path / "t1" / "table1.md").read_text()
    ours = next(t for t in table.splitlines() if t.startswith("| ec_ce"))
    assert f"{100 * result.test_macro_f1:.1f}" in ours and "| 2 |" in ours
    lkh = next(t for t in table.splitlines() if t.startswith("| lkh"))
    assert "| 100.0 |" in lkh  # the dataset's own annotator
    rows = json.loads((tmp_path / "t1" / "evaluation" / "results.json").read_text())["rows"]
    # baseline_limit=4 after --annotators is an override, not an annotator named so
    assert {r["method"] for r in rows} == {"ec_ce", "lkh"}
    assert all(r["routes"] <= 4 for r in rows if r["method"] == "lkh")
    assert (tmp_path / "t1" / "learning_curves.png").read_bytes()[:4] == b"\x89PNG"


@trains
def test_ctrl_c_leaves_the_table_as_it_was(
    tiny_dataset, trained_tiny, tmp_path, capsys, ctrl_c_after
):
    """A Ctrl-C mid-evaluation: exit 130 and one line; the earlier table1.md is untouched."""
    args = ["--data", str(tiny_dataset), "--run", trained_tiny.run_dir, "--out", str(tmp_path / "t"),
            "--annotators", "lkh", "baseline_limit=4", f"tracking={trained_tiny.tracking_uri}"]  # fmt: skip
    assert table1_main(args) == 0
    before = (tmp_path / "t" / "table1.md").read_bytes()
    capsys.readouterr()
    ctrl_c_after(0.2)  # the evaluation alone takes longer: classifier timing on 1000 routes
    assert table1_main([*args, "exact", "ortools"]) == 130
    assert (
        capsys.readouterr()
        .err.strip()
        .endswith("table1: interrupted (Ctrl-C); the table is as it was, rerun the same command")
    )
    assert (tmp_path / "t" / "table1.md").read_bytes() == before


@trains
def test_annotator_rows_of_an_earlier_evaluation_are_reused(tiny_dataset, trained_tiny, tmp_path):
    """Baselines first (no run), classifiers later: one table with both, LKH not relabelled."""
    uri = trained_tiny.tracking_uri
    base = tmp_path / "base"
    assert table1_main(
        ["--data", str(tiny_dataset), "--out", str(base), "--annotators", "lkh",
         "baseline_limit=4", f"tracking={uri}"]
    ) == 0  # fmt: skip
    assert table1_main(
        ["--data", str(tiny_dataset), "--run", trained_tiny.run_dir, "--out", str(tmp_path / "t"),
         "--reuse-annotators", str(base / "evaluation"), f"tracking={uri}"]
    ) == 0  # fmt: skip
    table = (tmp_path / "t" / "table1.md").read_text()
    scores = scores_of(table)
    assert scores.count("| lkh |") == 1 and scores.count("| ec_ce |") == 1
    fresh = json.loads((tmp_path / "t" / "evaluation" / "results.json").read_text())["rows"]
    assert {r["kind"] for r in fresh} == {"classifier"}


@trains
def test_validation_curves_have_one_point_per_epoch(trained_tiny):
    """Validation curves have one point per epoch."""
    from pipeline.table1.table import validation_curves

    curve = validation_curves([trained_tiny])["ec_ce"]
    assert [e for e, _ in curve] == [1, 2]
    assert all(0 <= f1 <= 1 for _, f1 in curve)


def test_a_bad_override_is_named(capsys):
    """A bad override to jobs/table1.py is named, exit 2."""
    assert table1_main(["--data", "x", "--out", "y", "baseline=3"]) == 2
    assert "bad override 'baseline=3'" in capsys.readouterr().err


def test_an_unknown_annotator_is_refused_before_any_work(tiny_dataset, tmp_path, capsys):
    """A misspelt annotator is one line and exit 2, and nothing is evaluated."""
    code = table1_main(
        ["--data", str(tiny_dataset), "--out", str(tmp_path / "t"), "--annotators", "lkh", "exakt"]
    )
    assert code == 2
    assert "unknown annotator 'exakt'" in capsys.readouterr().err
    assert not (tmp_path / "t" / "evaluation").exists()


def train_other(tiny_dataset, tmp_path, uri: str):
    """A second tiny run (EC_ce named ec_cbce, 1 epoch) beside ``trained_tiny``."""
    from pipeline.training.config import load_train_config
    from pipeline.training.train import train
    from tests.pipeline.conftest import TINY_MODEL

    config = load_train_config(
        "configs/model/ec_ce.yaml",
        [*TINY_MODEL, "trainer.max_epochs=1", f"output={tmp_path}/other", "name=ec_cbce",
         f"tracking.uri={uri}"],
    )  # fmt: skip
    return train(config, tiny_dataset)


@trains
def test_runs_scored_before_keep_their_rows_and_new_runs_are_scored(
    tiny_dataset, trained_tiny, tmp_path
):
    """--reuse-classifiers keeps an already scored run's rows as they were and scores a new run."""
    uri, out = trained_tiny.tracking_uri, tmp_path / "t"
    common = ["--data", str(tiny_dataset), "--out", str(out), "--annotators", f"tracking={uri}"]
    assert table1_main([*common, "--run", trained_tiny.run_dir]) == 0
    results = out / "evaluation" / "results.json"
    before = json.loads(results.read_text())["rows"]
    scored = json.loads((out / "evaluation" / "scored_runs.json").read_text())
    assert scored == {"ec_ce": trained_tiny.run_id}

    other = train_other(tiny_dataset, tmp_path, f"sqlite:///{tmp_path}/mlflow.db")
    runs = ["--run", trained_tiny.run_dir, "--run", other.run_dir]
    assert table1_main([*common, *runs, "--reuse-classifiers"]) == 0
    after = json.loads(results.read_text())["rows"]
    # timings differ run to run: equal floats mean the rows were kept, not scored again
    # (as JSON text: a split with no routes scores nan, and nan != nan)
    assert json.dumps([r for r in after if r["method"] == "ec_ce"]) == json.dumps(before)
    assert {r["split"] for r in after if r["method"] == "ec_cbce"} == {r["split"] for r in before}
    assert not (out / "evaluation.new").exists()
    table = (out / "table1.md").read_text()
    assert scores_of(table).count("| ec_ce |") == 1 and scores_of(table).count("| ec_cbce |") == 1
    # a third call scores nothing: the rows and the input-building cost measured before stay
    feature = json.loads(results.read_text())["feature_seconds_per_10k"]
    assert table1_main([*common, *runs, "--reuse-classifiers"]) == 0
    again = json.loads(results.read_text())
    assert json.dumps(again["rows"]) == json.dumps(after)
    assert again["feature_seconds_per_10k"] == feature > 0


@trains
def test_a_table_grows_from_committed_run_records_once_the_runs_are_gone(
    tiny_dataset, trained_tiny, tmp_path, capsys
):
    """OUT/runs/<run> stands in for a run whose checkpoints and MLflow store are gone."""
    import shutil

    uri, out = trained_tiny.tracking_uri, tmp_path / "t"
    common = ["--data", str(tiny_dataset), "--out", str(out), "--annotators", f"tracking={uri}"]
    assert table1_main([*common, "--run", trained_tiny.run_dir]) == 0
    record = out / "runs" / Path(trained_tiny.run_dir).name
    assert json.loads((record / "run.json").read_text())["run_id"] == trained_tiny.run_id
    assert [e for e, _ in json.loads((record / "curve.json").read_text())] == [1, 2]
    assert (record / "test_metrics.json").exists() and not (record / "classifier.pt").exists()
    before = json.loads((out / "evaluation" / "results.json").read_text())["rows"]

    # a later session on a fresh machine: a copy of the committed folder, a new run
    later = tmp_path / "later"
    shutil.copytree(out, later)
    header = "<!-- made by hand: the command and the data it ran on -->\n"
    (later / "table1.md").write_text(header + (later / "table1.md").read_text())
    other = train_other(tiny_dataset, tmp_path, f"sqlite:///{tmp_path}/other.db")
    copied = later / "runs" / record.name
    args = ["--data", str(tiny_dataset), "--out", str(later), "--annotators",
            f"tracking=sqlite:///{tmp_path}/other.db", "--reuse-classifiers",
            "--run", str(copied), "--run", other.run_dir]  # fmt: skip
    assert table1_main(args) == 0
    rows = json.loads((later / "evaluation" / "results.json").read_text())["rows"]
    assert json.dumps([r for r in rows if r["method"] == "ec_ce"]) == json.dumps(before)
    table = (later / "table1.md").read_text()
    assert scores_of(table).count("| ec_ce |") == 1 and scores_of(table).count("| ec_cbce |") == 1
    assert (later / "runs" / Path(other.run_dir).name / "curve.json").exists()
    assert table.startswith("<!-- made by hand: the command and the data it ran on -->\n### ")
    figure = (later / "learning_curves.png").read_bytes()

    # a record made before curves were kept, its store gone: the full figure is not replaced
    (copied / "curve.json").unlink()
    kept = json.loads((copied / "run.json").read_text())
    kept["tracking_uri"] = f"sqlite:///{tmp_path}/empty.db"
    (copied / "run.json").write_text(json.dumps(kept))
    capsys.readouterr()
    assert table1_main(args) == 0
    err = capsys.readouterr().err
    assert "no learning curve on record for ec_ce" in err
    assert not (tmp_path / "empty.db").exists()  # no stray store made where the old one was
    assert (later / "learning_curves.png").read_bytes() == figure
    assert (later / "learning_curves_partial.png").read_bytes()[:4] == b"\x89PNG"
