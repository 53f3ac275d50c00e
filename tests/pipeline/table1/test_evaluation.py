"""The Table-1 evaluation: classifier and annotator rows, files, MLflow run."""

from __future__ import annotations

import csv
import io

import pytest

torch = pytest.importorskip("torch")

from mlflow.tracking import MlflowClient  # noqa: E402

from jobs.evaluate import main as evaluate_main  # noqa: E402
from pipeline.table1.evaluation import SPLIT_WIDTH, Row, evaluate, markdown_table  # noqa: E402
from tests.conftest import trains  # noqa: E402
from tests.pipeline.conftest import train_tiny  # noqa: E402


@pytest.fixture(scope="module")
def evaluated(tiny_dataset, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("eval")
    run = train_tiny(tiny_dataset, tmp)
    uri = run.tracking_uri
    progress = io.StringIO()
    result = evaluate(
        tiny_dataset,
        [run.run_dir],
        tmp / "eval",
        annotators=("exact", "lkh", "concorde"),
        baseline_limit=3,
        tracking=uri,
        progress=progress,
    )
    (tmp / "progress.txt").write_text(progress.getvalue())
    return tmp, uri, result


@trains
def test_progress_says_each_row_started_before_its_result(evaluated):
    """A slow annotator row is announced with its route count before it is scored."""
    lines = (evaluated[0] / "progress.txt").read_text().splitlines()
    for split, routes in (("test", 3), ("cf", 3)):
        for method in ("exact", "lkh"):
            start = lines.index(
                f"{split:>{SPLIT_WIDTH}} {method:<22} labelling {routes} routes ..."
            )
            done = next(
                i
                for i, line in enumerate(lines)
                if line.startswith(f"{split:>{SPLIT_WIDTH}} {method} ") and "macro-F1" in line
            )
            assert start < done
    assert f"{'test':>{SPLIT_WIDTH}} {'ec_ce':<22} classifying 6 routes ..." in lines
    # every split's lines keep their columns, whatever the split's name
    assert {line.index(line.split()[1], SPLIT_WIDTH) for line in lines if line} == {SPLIT_WIDTH + 1}


@trains
def test_rows_cover_every_method_on_both_splits(evaluated):
    """The table has a row per method on the test and CF splits, with the routes each scored."""
    _, _, result = evaluated
    methods = ("ec_ce", "exact", "lkh", "concorde")
    main = {(r.method, r.split) for r in result.rows if r.split in ("test", "cf")}
    assert main == {(m, s) for m in methods for s in ("test", "cf")}
    ec = {r.split: r.routes for r in result.rows if r.method == "ec_ce"}
    assert ec["test"] == 6 and ec["cf"] == 4
    assert ec.get("cf_skips", 0) + ec.get("cf_visits_all", 4 - ec.get("cf_skips", 0)) == 4


@trains
def test_classifier_times_come_from_a_thousand_warm_routes(evaluated):
    """A 4-route split is timed on >= 1,000 warm routes, fp32 and bf16 both, n stated."""
    import re

    _, _, result = evaluated
    for row in (r for r in result.rows if r.kind == "classifier"):
        timed = int(re.search(r"timed on (\d+) warm routes", row.note).group(1))
        assert timed >= 1000 and "bf16" in row.note and row.seconds_per_10k > 0


def test_a_small_split_is_timed_in_full_batches():
    """3 routes repeated to 1,002 are timed in 2 forward passes of up to 512, not 334 of 3."""
    from pipeline.table1.evaluation import _timed_classify
    from rex.model import ClassifierConfig, EdgeClassifier
    from tests.model.test_classifier import tsptw_examples

    model = EdgeClassifier(ClassifierConfig("tsptw", hidden=16, heads=2, feedforward=16))
    sizes = []
    model.register_forward_hook(lambda module, args, out: sizes.append(out.shape[0]))
    predicted, per_route, timed = _timed_classify(model, tsptw_examples(3), batch_size=512)
    assert len(predicted) == 3 and timed == 1002 and per_route > 0
    assert sizes == [3, 512, 490]  # the warm-up pass, then the timed one


@pytest.mark.parametrize(("native", "said"), [(False, True), (True, False), (None, False)])
def test_a_bf16_time_says_when_this_cpu_emulates_bf16(tiny_dataset, monkeypatch, native, said):
    """On a CPU without native bf16 the row's bf16 time is marked as emulated."""
    from pipeline.dataset.shards import iter_dataset
    from pipeline.table1 import evaluation
    from rex.model import ClassifierConfig, EdgeClassifier

    monkeypatch.setattr(evaluation, "cpu_has_native_bf16", lambda: native)
    model = EdgeClassifier(ClassifierConfig("tsptw", hidden=16, heads=2, feedforward=16))
    samples = list(iter_dataset(tiny_dataset / "test"))[:2]
    row, _ = evaluation.score_classifier(model.eval(), "ec", samples, "test")
    assert row.routes == 2 and "bf16" in row.note
    assert (evaluation.EMULATED in row.note) is said


@trains
def test_the_table_explains_emulated_bf16_times_exactly_when_it_has_them(evaluated):
    """This machine's rows carry the mark iff torch says its CPU lacks bf16; so does the table."""
    from pipeline.table1.evaluation import BF16_REMARK, EMULATED
    from pipeline.training.config import cpu_has_native_bf16

    _, _, result = evaluated
    marked = [r for r in result.rows if EMULATED in r.note]
    assert bool(marked) is (cpu_has_native_bf16() is False)
    assert (BF16_REMARK in result.table_markdown) is bool(marked)


@trains
def test_the_ground_truth_annotator_agrees_with_itself(evaluated):
    """The dataset was labelled by the exact annotator: exact scores 100 %, on 3 routes."""
    _, _, result = evaluated
    exact = [r for r in result.rows if r.method == "exact"]
    assert {r.split for r in exact} >= {"test", "cf"}  # the rows exist: all() of none is True
    assert all(r.macro_f1 == pytest.approx(1.0) for r in exact)
    assert all(r.routes == 3 for r in exact if r.split in ("test", "cf"))
    assert all(r.seconds_per_10k > 0 for r in exact)


@trains
def test_an_annotator_missing_here_is_listed_as_unavailable(evaluated):
    """An annotator not installed here is listed as unavailable, not left out."""
    _, _, result = evaluated
    concorde = [r for r in result.rows if r.method == "concorde"]
    assert concorde  # listed, not left out
    assert all("unavailable" in r.note and r.routes == 0 for r in concorde)
    assert "| concorde | — | — | — | — |" in result.table_markdown


@trains
def test_table_files_and_mlflow_run_are_written(evaluated):
    """The table's CSV and markdown are written and logged to an MLflow run with its metrics."""
    tmp, uri, result = evaluated
    with open(tmp / "eval" / "table.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(result.rows) and rows[0]["method"] == "ec_ce"
    run = MlflowClient(uri).get_run(result.mlflow_run_id)
    assert run.data.metrics["macro_f1_pct.exact.test"] == pytest.approx(100.0)
    names = {a.path for a in MlflowClient(uri).list_artifacts(result.mlflow_run_id)}
    assert {"table.md", "table.csv", "results.json"} <= names


def test_markdown_puts_each_method_on_one_line():
    """The markdown table puts each method's splits on one line, a dash where none was scored."""
    rows = [
        Row("ec", "classifier", "test", 0.9, 1.5, 10),
        Row("ec", "classifier", "cf", 0.8, 1.4, 10),
        Row("lkh", "annotator", "test", 1.0, 60.0, 5, "1 failed"),
    ]
    table = markdown_table(rows, "t")
    assert "| ec | 90.0 | 1.50 | 80.0 | 1.40 |  |" in table
    assert "| lkh | 100.0 | 60.00 | — | — | 1 failed |" in table


def test_cf_column_scores_skipping_and_complete_counterfactuals_apart(tmp_path):
    """Best-effort CF routes are scored on their visits, in their own column, and counted."""
    from pipeline.dataset.config import load_config
    from pipeline.dataset.samples import make_shard, save_shard
    from tests.pipeline.conftest import CF_TSPTW

    config = load_config(None, [*CF_TSPTW, f"output={tmp_path}/data"])
    for split in ("test", "cf"):
        save_shard(config, make_shard(config, split, 0))
    result = evaluate(
        tmp_path / "data", [], tmp_path / "eval", annotators=("exact",), tracking="off"
    )
    by_split = {r.split: r for r in result.rows}
    skipping = by_split["cf_skips"].routes
    assert skipping >= 1 and by_split["cf_visits_all"].routes + skipping == by_split["cf"].routes
    # exact labels the dataset made: the exact annotator agrees on every kind, no failures
    assert all(
        r.macro_f1 == 1.0 and r.note == "made the labels: 100 % by construction"
        for r in result.rows
    )
    assert "CF skipping customers macro-F1 (%)" in result.table_markdown
    assert f"{skipping} of 12 counterfactual routes" in result.table_markdown


@trains
def test_a_copied_run_with_a_damaged_classifier_is_refused(evaluated, tiny_dataset, tmp_path):
    """The copy's own classifier.pt is scored (not the original's): garbage is an error."""
    import shutil

    from pipeline.table1.evaluation import classifier_row, load_split
    from rex.errors import RexError

    tmp, _, result = evaluated
    copy = tmp_path / "copied-run"
    shutil.copytree(tmp / "run", copy)
    samples = load_split(tiny_dataset / "test", 4)
    row, _ = classifier_row(copy, samples, "test")  # an intact copy scores like the original
    original = next(r for r in result.rows if r.method == "ec_ce" and r.split == "test")
    assert row.routes == 4 and 0.0 <= row.macro_f1 <= 1.0 and original.routes == 6
    (copy / "classifier.pt").write_bytes(b"garbage")
    with pytest.raises(RexError, match=r"cannot load a classifier from .*copied-run"):
        classifier_row(copy, samples, "test")


@trains
def test_two_runs_of_one_variant_get_rows_of_their_own(evaluated):
    """Two runs of one variant get rows named apart."""
    from pipeline.table1.evaluation import row_names

    tmp, _, _ = evaluated
    assert row_names([tmp / "run"]) == ["ec_ce"]
    assert row_names([tmp / "run", tmp / "run"]) == ["ec_ce (run)", "ec_ce (run)"]


@trains
def test_a_variant_named_with_a_plus_gets_mlflow_safe_metric_names(tmp_path):
    """'ec_ce+dihedral' cannot be part of an MLflow metric name; its safe form can, and is logged."""
    from mlflow.tracking import MlflowClient

    from pipeline.table1.evaluation import metric_safe

    assert metric_safe("ec_ce+whole_route+dihedral") == "ec_ce-whole_route-dihedral"
    assert metric_safe("ec_ce") == "ec_ce"
    client = MlflowClient(f"sqlite:///{tmp_path}/mlflow.db")
    run = client.create_run(client.create_experiment("names"))
    client.log_metric(run.info.run_id, f"macro_f1.{metric_safe('ec_ce+dihedral')}.test", 0.9)
    assert client.get_run(run.info.run_id).data.metrics == {"macro_f1.ec_ce-dihedral.test": 0.9}


@trains
def test_the_job_takes_overrides_after_the_annotator_names(evaluated, tiny_dataset, capsys):
    """``--annotators lkh output=DIR baseline_limit=2``: two overrides, not annotators."""
    tmp, uri, _ = evaluated
    out = tmp / "job"
    code = evaluate_main(
        ["--data", str(tiny_dataset), "--annotators", "lkh", f"output={out}",
         "baseline_limit=2", f"tracking={uri}"]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    rows = list(csv.DictReader(io.StringIO((out / "table.csv").read_text())))
    assert {r["method"] for r in rows} == {"lkh"}


@trains
def test_ctrl_c_during_the_job_writes_nothing(
    evaluated, tiny_dataset, tmp_path, capsys, ctrl_c_after
):
    """Exit 130 and one line; no table.md, since the tables are written once at the end."""
    tmp, uri, _ = evaluated
    ctrl_c_after(0.2)
    code = evaluate_main(
        ["--data", str(tiny_dataset), "--run", str(tmp / "run"),
         "--annotators", "exact", "lkh", "ortools", f"output={tmp_path / 'e'}", f"tracking={uri}"]
    )  # fmt: skip
    assert code == 130
    assert "evaluate: interrupted (Ctrl-C)" in capsys.readouterr().err
    assert not (tmp_path / "e" / "table.md").exists()
