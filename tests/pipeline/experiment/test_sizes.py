"""The sizes table: rows resolved from the experiment file, README sections rewritten in place."""

from __future__ import annotations

from pathlib import Path

import yaml

from pipeline.experiment.sizes import BEGIN, END, replace_section, sizes_markdown
from pipeline.experiment.spec import load_experiment
from tests.pipeline.experiment.test_runner import tiny_config


def test_a_readme_section_is_replaced_and_the_text_around_it_kept(tmp_path):
    """The second write replaces the first between the markers; text before and after stays."""
    readme = tmp_path / "README.md"
    readme.write_text("# Results\n\nabove\n")
    begin = BEGIN.format(out="sizes")
    replace_section(readme, begin, "first table\n")
    readme.write_text(readme.read_text() + "\nbelow\n")
    replace_section(readme, begin, "second table\n")
    text = readme.read_text()
    assert text == (
        "# Results\n\nabove\n\n## Routes larger than training\n\n"
        f"{begin}\nsecond table\n{END}\n\nbelow\n"
    )


def test_a_row_without_its_classifier_is_listed_as_waiting_with_the_reason(tmp_path):
    """Before any training the tiny experiment's row says which training it waits for."""
    plan = load_experiment(tiny_config(tmp_path))
    text = sizes_markdown(list(plan.sizes))
    assert "| TSPTW |" not in text
    assert "- ec_ce_on_12 (tsptw8/ec_ce on N = 12): waiting for the training tsptw8/ec_ce" in text


def test_a_shipped_classifier_that_is_not_there_waits_and_needs_no_dataset(tmp_path, monkeypatch):
    """A row on a shipped name absent from models/ waits without asking for its dataset."""
    from pipeline.experiment.status import needed_datasets

    monkeypatch.setenv("REX_MODELS", str(tmp_path / "models"))
    config = tiny_config(tmp_path)
    data = yaml.safe_load(config.read_text())
    data["sizes"]["rows"] = {
        "shipped_20": {"classifier": "shipped:tsptw20/ec_ce", "dataset": "tsptw12"}
    }
    data["tables"]["tsptw8"].update(variants=[], ship=[])
    config.write_text(yaml.safe_dump(data, sort_keys=False))
    plan = load_experiment(config)
    (step,) = plan.sizes
    assert step.waiting_reason() == "waiting for tsptw20/ec_ce to be shipped (models/)"
    assert "tsptw12" not in needed_datasets(plan)


def test_a_record_names_a_classifier_under_the_root_relative_to_it(tmp_path, monkeypatch):
    """Under the working directory (the experiment's root) a path is relative; a shipped model
    read from the code's own models/ (a Ray job's copy) is models/...; else as given."""
    from pipeline.experiment.sizes import _as_given
    from rex.model.shipped import models_dir

    monkeypatch.delenv("REX_MODELS", raising=False)
    (tmp_path / "models").mkdir()
    monkeypatch.chdir(tmp_path)
    assert _as_given(tmp_path / "models" / "classifier.pt") == "models/classifier.pt"
    assert _as_given(Path("/elsewhere/classifier.pt")) == "/elsewhere/classifier.pt"
    shipped = models_dir() / "tsptw20" / "ec_ce" / "classifier.pt"
    assert _as_given(shipped) == "models/tsptw20/ec_ce/classifier.pt"


def test_a_row_is_scored_alone_while_the_classifier_beside_it_trains_then_again(tmp_path):
    """The shipped TSPTW-20 EC_ce on TSPTW-8 routes beside a training not run yet: the row is
    scored alone and says what it waits for; once that training has a classifier (here the
    same weights) the record is stale, and scored again it holds both, 0.0 pp apart."""
    import json
    import shutil

    from pipeline.dataset.samples import make_shard, save_shard, shard_count
    from pipeline.experiment.sizes import score_row
    from pipeline.experiment.status import size_state
    from pipeline.table1.evaluation import classifier_macro_f1, load_split
    from rex.model import load_classifier

    config = tiny_config(tmp_path)
    data = yaml.safe_load(config.read_text())
    data["sizes"]["rows"] = {
        "shipped_on_8": {
            "classifier": "shipped:tsptw20/ec_ce", "dataset": "tsptw8", "beside": "tsptw8/ec_ce",
        }
    }  # fmt: skip
    config.write_text(yaml.safe_dump(data, sort_keys=False))
    (step,) = load_experiment(config).sizes
    routes = step.dataset.config
    for index in range(shard_count(routes, "test")):
        save_shard(routes, make_shard(routes, "test", index))
    own, beside = step.paths()
    assert beside is None and step.waiting_reason() is None
    assert step.beside_waiting() == "waiting for the training tsptw8/ec_ce"

    record = json.loads(Path(score_row(step, step.paths())).read_text())
    samples = load_split(Path(routes.output) / "test", step.limit)
    assert record["beside"] is None
    assert record["classifier"]["macro_f1"] == classifier_macro_f1(load_classifier(own), samples)
    assert step.is_current()
    assert size_state(step, set()) == {
        "state": "waiting",
        "reason": "scored alone; beside it: waiting for the training tsptw8/ec_ce",
    }
    own_f1 = f"{100 * record['classifier']['macro_f1']:.1f}"
    row = f"| {own_f1} | waiting for the training tsptw8/ec_ce | — |"
    assert row in sizes_markdown([step])

    trained = step.beside.training.run_dir  # the training ends with the shipped weights
    trained.mkdir(parents=True)
    shutil.copy(own, trained / "classifier.pt")
    (trained / "run.json").write_text(json.dumps({"run_id": "r", "name": "ec_ce"}))
    assert not step.is_current() and step.beside_waiting() is None
    record = json.loads(Path(score_row(step, step.paths())).read_text())
    assert record["beside"]["macro_f1"] == record["classifier"]["macro_f1"]
    assert step.is_current() and size_state(step, set())["state"] == "done"
    assert f"| {own_f1} | {own_f1} (tsptw8/ec_ce) | +0.0 |" in sizes_markdown([step])
