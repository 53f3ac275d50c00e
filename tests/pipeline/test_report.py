"""rex report: an HTML page of an MLflow experiment, rendered in headless Chromium."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")

from pipeline.evaluation import evaluate
from pipeline.report import build_report
from pipeline.train_config import load_train_config
from pipeline.training import train
from rex.errors import RexError
from tests.browser import SCREENSHOTS, headless_page
from tests.pipeline.conftest import TINY_MODEL


@pytest.fixture(scope="module")
def report(tiny_dataset, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("report")
    uri = f"sqlite:///{tmp}/mlflow.db"
    runs = []
    for variant in ("ec_ce", "ec_minus_dec_cbce"):
        config = load_train_config(
            f"configs/model/{variant}.yaml",
            [*TINY_MODEL, "trainer.max_epochs=2", f"output={tmp}/{variant}", f"tracking.uri={uri}",
             "tracking.experiment=report-test"],
        )  # fmt: skip
        runs.append(train(config, tiny_dataset).run_dir)
    evaluate(tiny_dataset, runs, tmp / "eval", annotators=("exact",), baseline_limit=2,
             tracking=uri, experiment="report-test")  # fmt: skip
    return build_report("report-test", tmp / "site", uri), uri


def test_the_page_holds_table_curves_figures_and_cards(report):
    path, _ = report
    page = path.read_text()
    assert "<h2>Table 1" in page and "<td>ec_ce</td>" in page and "<td>exact</td>" in page
    assert "<td>ec_minus_dec_cbce</td>" in page and "counterfactual macro-F1" in page
    assert page.count('alt="training curves"') == 2
    assert page.count('alt="sequential confusion"') == 2
    assert "tsptw-8 dataset" in page  # the dataset card's title


def test_an_unknown_experiment_names_the_known_ones(report):
    _, uri = report
    with pytest.raises(RexError, match=r"no MLflow experiment 'nope'.*report-test"):
        build_report("nope", "/tmp/unused-report", uri)


@pytest.mark.slow
def test_the_report_renders_in_headless_chromium(report):
    path, _ = report
    with headless_page(1200, 900) as page:
        page.goto(path.as_uri())
        assert page.locator("table tr").count() >= 3
        widths = page.eval_on_selector_all("img", "imgs => imgs.map(i => i.naturalWidth)")
        assert len(widths) >= 4 and all(w > 100 for w in widths)  # every embedded image decoded
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        shot = SCREENSHOTS / "report.png"
        page.screenshot(path=str(shot), full_page=True)
    assert shot.stat().st_size > 10_000


def test_a_report_without_a_store_fails_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from rex.cli import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert main(["report", "--experiment", "nope", "--out", "report"]) == 2
    assert "no MLflow store" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
