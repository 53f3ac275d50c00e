"""The dataset card: the paper's Table-2 class ratio beside the dataset's, and its task."""

from __future__ import annotations

import pytest

from pipeline.dataset.card import write_card
from tests.pipeline.dataset.test_provenance import make_all

TINY = [
    "customers=20",
    "splits.train=2",
    "splits.val=0",
    "splits.test=0",
    "splits.cf=0",
    "shard_size=2",
    "route_solver.name=pyvrp",
    "route_solver.options={iterations: 20}",
    "annotator=lkh",
    "audit.fraction=0",
]


@pytest.mark.parametrize(
    ("problem", "rules", "row", "says"),
    [
        ("cvrp", [], "| paper, Table 2 (train) | 56.1 % | 43.9 % |", "the task differs: rex's"),
        (
            "cvrp",
            ["cvrp_kept=reference"],
            "| 56.1 % | 43.9 % |",
            "(128K instances); the same task.",
        ),
        ("tsptw", [], "| paper, Table 2 (train) | 61.9 % | 38.1 % |", "19 customers and the depot"),
    ],
)
def test_a_card_sets_the_papers_class_ratio_beside_its_own(tmp_path, problem, rules, row, says):
    """An N = 20 card ends its class-ratio table with the paper's row and names the task."""
    config = make_all([f"problem={problem}", *TINY, *rules], tmp_path / "d")
    card = write_card(config).read_text()
    table = card.split("## Class ratios", 1)[1].split("Share of each class", 1)[0]
    assert row in table and says in table
    assert table.index("| train |") < table.index("| paper, Table 2")


def test_a_size_the_paper_does_not_report_has_no_paper_row(tmp_path):
    """No paper row for TSPTW-12: the paper has no such dataset to set beside it."""
    config = make_all(["problem=tsptw", *TINY, "customers=12"], tmp_path / "d")
    assert "paper, Table 2" not in write_card(config).read_text()


def _entry(made_at, seconds):
    from pipeline.dataset.shards import ShardEntry

    return ShardEntry("s", 1, 1, "x", 0, 0, "h", made_at=made_at, seconds=seconds)


@pytest.mark.parametrize(
    ("spans", "expected"),
    [
        ([(10, 10), (20, 10)], (20.0, 2)),  # one after the other
        ([(10, 10), (15, 10)], (15.0, 2)),  # side by side: the overlap counts once
        ([(10, 10), (1000, 10)], (20.0, 2)),  # the gap between two runs does not count
        ([(30, 30), (20, 5)], (30.0, 2)),  # one inside the other
        ([(10, 10), (None, None)], (10.0, 1)),  # an entry without times is not counted
    ],
)
def test_making_time_is_the_union_of_the_shards_intervals(spans, expected):
    """Wall time counts overlapping shards once and skips the hours between runs."""
    from pipeline.dataset.card import making_time

    assert making_time([_entry(*span) for span in spans]) == expected


def test_a_card_gives_the_wall_time_and_rate_its_shards_record(tmp_path):
    """The card's making time and instances per second come from the manifest's entries."""
    import json

    from pipeline.dataset.card import split_summary

    config = make_all(["problem=tsptw", *TINY, "splits.train=4"], tmp_path / "d")
    manifest = tmp_path / "d" / "train" / "manifest.json"
    data = json.loads(manifest.read_text())
    assert all(e["seconds"] is None for e in data["shards"])  # made outside a job: not timed
    assert "of wall time" not in write_card(config).read_text()  # nothing recorded: no claim
    data["shards"][0].update(made_at=1000.0, seconds=1800.0)
    manifest.write_text(json.dumps(data))
    assert (
        "Made in 30 min of wall time (recorded for 1 of 2 shards)" in write_card(config).read_text()
    )
    data["shards"][1].update(made_at=2800.0, seconds=1800.0)
    manifest.write_text(json.dumps(data))
    card = write_card(config).read_text()
    assert "Made in 1.0 h of wall time: 0.00 instances per second" in card
    assert split_summary(config, "train").wall_seconds == 3600.0
    data["shards"][0].update(made_at=10.0, seconds=2.0)
    data["shards"][1].update(made_at=12.0, seconds=2.0)
    manifest.write_text(json.dumps(data))
    assert "Made in 4 s of wall time: 1.00 instances per second" in write_card(config).read_text()


def test_a_published_card_is_the_card_its_figure_and_summary_byte_for_byte(tmp_path):
    """publish_card copies the card, class-ratio figure and manifest summary, no shard, and nothing unchanged."""
    from pipeline.dataset.card import CARD_FILES, publish_card

    config = make_all(["problem=tsptw", *TINY, "splits.train=4"], tmp_path / "d")
    write_card(config)
    to = tmp_path / "results" / "tsptw"
    written = publish_card(config, to)
    assert sorted(p.name for p in written) == sorted(CARD_FILES)
    assert sorted(p.name for p in to.iterdir()) == sorted(CARD_FILES)  # no shard, no temp file
    for name in CARD_FILES:
        assert (to / name).read_bytes() == (tmp_path / "d" / name).read_bytes()
    before = {p: p.stat().st_mtime_ns for p in to.iterdir()}
    assert publish_card(config, to) == []  # the same card again: nothing rewritten
    assert before == {p: p.stat().st_mtime_ns for p in to.iterdir()}
    (tmp_path / "d" / "class_ratio_train.png").unlink()  # a card without its figure
    (to / "README.md").write_text("an older card\n")
    assert [p.name for p in publish_card(config, to)] == ["README.md"]
    assert (to / "README.md").read_bytes() == (tmp_path / "d" / "README.md").read_bytes()


def test_committed_cards_show_their_output_as_a_user_writes_it():
    """No card under results/datasets/ prints the absolute output folder of the machine that made it."""
    import re
    from pathlib import Path

    cards = sorted(Path("results/datasets").glob("*/README.md"))
    assert cards
    for card in cards:
        output = re.search(r"^output: (.+)$", card.read_text(), re.MULTILINE)
        assert output is not None and not output.group(1).startswith("/"), card


def test_a_card_is_current_until_a_split_file_or_the_given_config_changes(tmp_path):
    """card_is_current holds after write_card, and not once a manifest or the config as given changes."""
    import dataclasses
    import os

    from pipeline.dataset.card import card_is_current

    config = make_all(["problem=tsptw", *TINY], tmp_path / "d")
    assert not card_is_current(config)  # no card yet
    write_card(config)
    assert card_is_current(config)
    noted = dataclasses.replace(
        config, audit=dataclasses.replace(config.audit, goal=1.0, goal_note="the gate is looser")
    )
    assert not card_is_current(noted)  # a goal and its note print in the card
    manifest = tmp_path / "d" / "train" / "manifest.json"
    info = manifest.stat()
    os.utime(manifest, ns=(info.st_atime_ns, info.st_mtime_ns + 1_000_000))
    assert not card_is_current(config)  # the manifest was rewritten since the card
    write_card(config)
    assert card_is_current(config)
    (tmp_path / "d" / ".card-inputs.json").write_text('{"config": ')  # a stamp cut short
    assert not card_is_current(config)
