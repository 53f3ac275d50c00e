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
