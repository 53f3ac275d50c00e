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
    """Under the working directory (the experiment's root) a path is relative; else as given."""
    from pipeline.experiment.sizes import _as_given

    (tmp_path / "models").mkdir()
    monkeypatch.chdir(tmp_path)
    assert _as_given(tmp_path / "models" / "classifier.pt") == "models/classifier.pt"
    assert _as_given(Path("/elsewhere/classifier.pt")) == "/elsewhere/classifier.pt"
