"""rex report: an HTML page of an MLflow experiment, rendered in headless Chromium."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

pytest.importorskip("torch")

from pipeline.evaluation import evaluate
from pipeline.report import build_report
from pipeline.train_config import load_train_config
from pipeline.training import train
from rex.errors import RexError
from tests.pipeline.conftest import TINY_MODEL

SCREENSHOTS = Path(__file__).resolve().parents[2] / "out" / "screenshots"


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
    playwright = pytest.importorskip("playwright.sync_api")
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (apt-get install chromium)")
    path, _ = report
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=chromium,
            args=["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"],
        )  # fmt: skip
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        page.goto(path.as_uri())
        assert page.locator("table tr").count() >= 3
        widths = page.eval_on_selector_all("img", "imgs => imgs.map(i => i.naturalWidth)")
        assert len(widths) >= 4 and all(w > 100 for w in widths)  # every embedded image decoded
        SCREENSHOTS.mkdir(parents=True, exist_ok=True)
        shot = SCREENSHOTS / "report.png"
        page.screenshot(path=str(shot), full_page=True)
        browser.close()
    assert shot.stat().st_size > 10_000
