"""The README's N = 50 datasets block: a row per declared dataset, its figures from its card."""

from __future__ import annotations

import pytest

from pipeline.dataset.card import write_card
from pipeline.dataset.cards_glance import (
    END,
    START,
    card_figures,
    dataset_label,
    dataset_row,
    datasets_readme,
)
from pipeline.dataset.config import load_config
from pipeline.dataset.samples import make_shard, missing_shards, save_shard
from rex.errors import RexError
from tests.pipeline.conftest import SMALL_TSPTW8


def test_the_committed_tsptw50_card_gives_its_figures():
    """Wall time, pace, agreement and class ratios as the card prints them."""
    figures = card_figures("results/datasets/tsptw50/README.md")
    assert (figures.wall_time, figures.pace) == ("11.3 h", "3.88")
    assert (figures.agreement, figures.edges) == ("99.81", 94518)
    assert figures.ratios["train"] == ["36.8", "63.2"]
    assert figures.ratios["paper"] == ["35.0", "65.0"]


def test_a_card_the_job_writes_is_read_back(tmp_path):
    """A dataset made here (LKH labels, audited), each shard timed: the row quotes its card."""
    config = load_config(None, [*SMALL_TSPTW8, "annotator=lkh", f"output={tmp_path / 'tsptw8'}"])
    for split, index in missing_shards(config):
        save_shard(config, make_shard(config, split, index), seconds=2.0)
    card = write_card(config)
    figures = card_figures(card)
    text = card.read_text()
    assert figures.wall_time and f"Made in {figures.wall_time} of wall time" in text
    assert f"{figures.pace} instances per second" in text
    assert f"Overall agreement {figures.agreement} % on {figures.edges} edges" in text
    row = dataset_row("tsptw8", config, tmp_path)
    assert row.startswith(f"| TSPTW-8 | made ([card]({tmp_path.as_posix()}/tsptw8/README.md)) |")
    assert f"{figures.wall_time}, {figures.pace} instances/s" in row
    assert " : ".join(figures.ratios["train"]) in row


def test_a_dataset_without_a_card_is_not_made_yet(tmp_path):
    """No card under the cards folder: the row says so, with no figures."""
    config = load_config("configs/data/cvrp50_reference.yaml", [])
    assert dataset_row("cvrp50_reference", config, tmp_path) == (
        "| CVRP-50, reference rule | not made yet | | | |"
    )


def test_a_test_only_set_is_named_and_shows_its_test_classes():
    """The sizes table's TSPTW-100 set: its label says so; its empty train split is skipped."""
    config = load_config(
        "configs/data/tsptw50.yaml",
        ["customers=100", "splits.train=0", "splits.val=0", "splits.test=1000", "splits.cf=0"],
    )
    assert dataset_label(config) == "TSPTW-100 test (1,000 routes)"
    row = dataset_row("tsptw100_test", config, "results/datasets")
    assert row.endswith("| test: 23.4 : 76.6 |")


def test_a_file_that_is_not_a_card_is_named(tmp_path):
    """A README without a class-ratio table is refused, naming it."""
    (tmp_path / "README.md").write_text("# notes\n")
    with pytest.raises(RexError, match="no class-ratio table; not a dataset card"):
        card_figures(tmp_path / "README.md")


def test_the_block_replaces_only_what_stands_between_its_markers(tmp_path):
    """Text around the markers is kept; a README without them is refused, naming them."""
    config = load_config("configs/data/cvrp50.yaml", [])
    text = f"intro\n{START}\nold\n{END}\nafter\n"
    new = datasets_readme(text, [("cvrp50", config)], tmp_path)
    assert new.startswith(f"intro\n{START}\n| dataset |") and new.endswith(f"{END}\n\nafter\n")
    assert "| CVRP-50 | not made yet |" in new and "old" not in new
    with pytest.raises(RexError, match="expected the markers"):
        datasets_readme("no markers\n", [("cvrp50", config)], tmp_path)
