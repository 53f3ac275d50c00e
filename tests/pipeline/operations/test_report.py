"""rex report: an HTML page of an MLflow experiment, rendered in headless Chromium."""

from __future__ import annotations

import pytest

pytest.importorskip("torch")

from pipeline.operations.report import build_report
from pipeline.table1.evaluation import evaluate
from pipeline.training.config import load_train_config
from pipeline.training.train import train
from rex.errors import RexError
from tests.browser import SCREENSHOTS, headless_page
from tests.pipeline.conftest import TINY_MODEL

pytestmark = pytest.mark.mlflow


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
    """The report page holds Table 1, each run's curves and confusion figure, and the card."""
    path, _ = report
    page = path.read_text()
    assert "<h2>Table 1" in page and "<td>ec_ce</td>" in page and "<td>exact</td>" in page
    assert "<td>ec_minus_dec_cbce</td>" in page and "counterfactual macro-F1" in page
    assert page.count('alt="training curves"') == 2
    assert page.count('alt="sequential confusion"') == 2
    assert "tsptw-8 dataset" in page  # the dataset card's title
    assert page.count("<figcaption>Loss and macro-F1 per epoch") == 2


def test_a_figure_the_dataset_card_shows_is_not_shown_again(report):
    """Both runs trained on one dataset: its class-ratio figure appears once, in its card."""
    path, _ = report
    page = path.read_text()
    assert page.count('alt="class ratio per step"') == 1
    assert page.index('alt="class ratio per step"') > page.index('<div class="card">')


def test_a_tsptw_table_says_nothing_of_pctsptw_labels(report):
    """The caption's PCTSPTW note belongs to the PCTSPTW table only."""
    path, _ = report
    assert "PCTSPTW" not in path.read_text().split("<h2>Training runs")[0]


def test_the_card_is_rendered_not_printed(report):
    """Card markdown becomes headings and tables, its figure is embedded, nothing raw is left."""
    path, _ = report
    page = path.read_text()
    card = page[page.index('<div class="card">') :]
    assert ("<table>" in card and "</h3>" in card) or "</h4>" in card
    assert "|---|" not in card and "```" not in card and "![" not in card
    assert 'alt="class ratio per step" src="data:image/png;base64,' in card


def test_table_one_says_what_each_row_is_compared_with(report):
    """Table 1 in the report names its comparison, its sample counts and the runs it reads."""
    path, _ = report
    page = path.read_text()
    assert "paper, actual (%)" in page and "(n = " in page
    assert "made the labels: 100 % by construction" in page  # the exact row
    assert "rex report: experiment report-test" in page and "2 training runs" in page
    assert "rex rex" not in page and "1 training runs" not in page


def test_the_evaluation_run_links_the_training_runs_it_scored(report):
    """The evaluation run records the ids of the training runs it scored."""
    from mlflow.tracking import MlflowClient

    _, uri = report
    client = MlflowClient(uri)
    experiment = client.get_experiment_by_name("report-test")
    runs = client.search_runs([experiment.experiment_id])
    evaluation = next(r for r in runs if r.data.tags.get("kind") == "evaluation")
    trained = {r.info.run_id for r in runs if "model.hidden" in r.data.params}
    assert set(evaluation.data.tags["trained_runs"].split(",")) == trained
    assert evaluation.data.params["labels_by"] == "exact"
    training = next(r for r in runs if "model.hidden" in r.data.params)
    assert "max_epochs" in training.data.params and "precision" in training.data.params
    assert not any("/" in key for key in training.data.params)  # no loss/beta next to loss.beta
    assert experiment.tags.get("mlflow.experimentKind") == "custom_model_development"


def test_an_unknown_experiment_names_the_known_ones(report):
    """An unknown experiment is refused, listing the experiments the store has."""
    _, uri = report
    with pytest.raises(RexError, match=r"no MLflow experiment 'nope'.*report-test"):
        build_report("nope", "/tmp/unused-report", uri)


@pytest.mark.slow
def test_the_report_renders_in_headless_chromium(report):
    """The report renders in Chromium with every table row and image decoded."""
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
    """rex report without an MLflow store is exit 2 and writes nothing."""
    from rex.cli import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert main(["report", "--experiment", "nope", "--out", "report"]) == 2
    assert "no MLflow store" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
