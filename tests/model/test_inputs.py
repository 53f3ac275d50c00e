"""Classifier inputs: shapes, padding values and mismatched labels."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from rex.errors import RexError  # noqa: E402
from rex.model import collate, examples_from_routes  # noqa: E402
from rex.model.inputs import IGNORE  # noqa: E402
from rex.problems import generate  # noqa: E402


def test_collate_pads_after_the_last_step_and_ignores_padding_labels():
    """Post-padding: masks, IGNORE labels, graphs indexed per route."""
    a = generate("tsptw", 4, 1)
    b = generate("tsptw", 6, 2)
    ex_a = examples_from_routes(a, [(0, 1, 2, 3, 4, 0)], [(0, 1, 0, 1, 0)])
    ex_b = examples_from_routes(b, [(0, 6, 5, 4, 3, 2, 1, 0)], [(1,) * 7])
    batch = collate([ex_a, ex_b])
    assert batch.graphs.shape == (2, 7, 4)
    assert batch.node_mask.sum(dim=1).tolist() == [5, 7]
    assert batch.step_mask.sum(dim=1).tolist() == [5, 7]
    assert batch.labels[0].tolist() == [0, 1, 0, 1, 0, IGNORE, IGNORE]
    assert batch.tails[1].tolist() == [0, 6, 5, 4, 3, 2, 1]
    assert batch.heads[0, :5].tolist() == [1, 2, 3, 4, 0]
    assert batch.route_graph.tolist() == [0, 1]


def test_label_count_must_match_the_edges():
    """Four labels for a five-edge route is an error naming both counts."""
    inst = generate("tsptw", 4, 1)
    with pytest.raises(RexError, match="5 edges but 4 labels"):
        examples_from_routes(inst, [(0, 1, 2, 3, 4, 0)], [(0, 1, 0, 1)])
