"""Prizes and penalties as the classifier reads them: unchanged in the training frame."""

from __future__ import annotations

import numpy as np
import pytest

from rex.problems import generate
from rex.problems.coords_scale import in_other_frame
from rex.problems.prizes import prize_frame
from tests.conftest import feasible_route


def _features(instance, route):
    """Node and state features of ``route``, one route and many at once (asserted equal)."""
    nodes, states = type(instance).features_of_many([instance], np.array([route]))
    np.testing.assert_array_equal(nodes[0], instance.node_features())
    np.testing.assert_array_equal(states[0], instance.state_features(route))
    return nodes[0], states[0]


@pytest.mark.parametrize("problem", ["pctsp", "pctsptw"])
def test_a_generated_instance_reads_its_prizes_and_penalties_unchanged(problem):
    """Divisors 1.0: the prize columns are the instance's own values (training features)."""
    instance = generate(problem, 12, 4)
    assert prize_frame(instance) == (1.0, 1.0)
    nodes, _ = _features(instance, feasible_route(instance, np.random.default_rng(0), 4))
    np.testing.assert_array_equal(nodes[:, 2], instance.prizes.astype(np.float32))
    np.testing.assert_array_equal(nodes[:, 3], instance.penalties.astype(np.float32))


@pytest.mark.parametrize("problem", ["pctsp", "pctsptw"])
def test_prizes_and_penalties_read_the_same_in_any_frame(problem):
    """x10 or x1000 travel costs and prizes x250: the same features; penalties divided by
    the coordinates' extent, as the coordinates are, prizes relative to min_prize."""
    instance = generate(problem, 12, 6)
    route = feasible_route(instance, np.random.default_rng(1), 6)
    extent = float((instance.coords.max(axis=0) - instance.coords.min(axis=0)).max())
    read = {}
    for factor in (10.0, 1000.0):
        moved = in_other_frame(instance, factor, (135.0, 35.0), prize_factor=250.0)
        assert prize_frame(moved)[0] == pytest.approx(250.0 * instance.min_prize)
        read[factor] = _features(moved, route)
    for column in (0, 1):  # nodes, then states
        np.testing.assert_allclose(read[10.0][column], read[1000.0][column], rtol=1e-5, atol=1e-6)
    nodes, states = read[1000.0]
    np.testing.assert_allclose(nodes[:, 2], instance.prizes, rtol=1e-5)
    np.testing.assert_allclose(nodes[:, 3], instance.penalties / extent, rtol=1e-5)
    _, original = _features(instance, route)
    np.testing.assert_allclose(states[:, 0], original[:, 0], rtol=1e-5)  # prize collected
    np.testing.assert_allclose(states[:, 1], original[:, 1] / extent, rtol=1e-5, atol=1e-7)


def test_a_min_prize_of_at_most_one_reads_prizes_unchanged_whatever_the_coordinates():
    """Prizes are divided only when min_prize exceeds 1; penalties follow the coordinates."""
    moved = in_other_frame(generate("pctsp", 10, 2), 50.0)
    prize, penalty = prize_frame(moved)
    assert prize == 1.0 and penalty > 1.0
