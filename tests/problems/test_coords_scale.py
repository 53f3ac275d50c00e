"""Coordinates the classifier reads: unchanged in the unit square, else scaled into it."""

from __future__ import annotations

import numpy as np
import pytest

from rex.problems import generate
from rex.problems.coords_scale import in_other_frame, in_unit_square, unit_square
from tests.conftest import feasible_route


def test_coordinates_in_the_unit_square_are_read_unchanged():
    """A generated instance's coordinates are the very array (training features do not move)."""
    coords = generate("tsptw", 20, 1).coords
    assert unit_square(coords) is coords


def test_other_coordinates_span_the_unit_square_on_their_longer_axis():
    """x spans 100 to 900, y 50 to 450: x maps onto [0, 1], y onto [0, 0.5], shapes kept."""
    coords = np.array([[100.0, 50.0], [900.0, 450.0], [500.0, 250.0]])
    scaled = unit_square(coords)
    np.testing.assert_allclose(scaled, [[0.0, 0.0], [1.0, 0.5], [0.5, 0.25]])
    assert in_unit_square(scaled) and not in_unit_square(coords)


def test_every_node_at_one_point_reads_as_the_origin():
    """No extent to divide by: every node at (0, 0), not NaN."""
    assert unit_square(np.full((4, 2), 7.0)).tolist() == [[0.0, 0.0]] * 4


@pytest.mark.parametrize("problem", ["tsptw", "pctsp", "pctsptw", "cvrp"])
def test_the_classifier_reads_the_same_coordinates_at_any_scale_outside_the_square(problem):
    """x10 and x1000 give the same coordinate features, one route or many at once."""
    instance = generate(problem, 12, 5)
    rng = np.random.default_rng(0)
    route = feasible_route(instance, rng, 3)
    if instance.multi_vehicle:
        route = route[: route.index(0, 1) + 1]
    features = {}
    for factor in (10.0, 1000.0):
        big = in_other_frame(instance, factor)
        nodes, _ = type(big).features_of_many([big], np.array([route]))
        np.testing.assert_allclose(nodes[0], big.node_features(), rtol=1e-6)
        features[factor] = big.node_features()[:, :2]
    np.testing.assert_allclose(features[10.0], features[1000.0], rtol=1e-5)
    low = instance.coords.min(axis=0)  # moved to the origin, divided by the larger extent
    extent = (instance.coords.max(axis=0) - low).max()
    np.testing.assert_allclose(features[10.0], (instance.coords - low) / extent, rtol=1e-5)


def test_an_instance_in_another_frame_has_the_same_routes_costs_scaled():
    """x1000 and shifted: every route's length is 1000 times, its feasibility the same."""
    instance = generate("tsptw", 8, 2)
    route = feasible_route(instance, np.random.default_rng(1), 2)
    moved = in_other_frame(instance, 1000.0, (135.0, 35.0))
    np.testing.assert_allclose(moved.distances, 1000 * instance.distances, rtol=1e-9)
    assert moved.evaluate([route]).feasible == instance.evaluate([route]).feasible
