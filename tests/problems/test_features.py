"""Classifier node and state features follow the reference code's definitions."""

from __future__ import annotations

import numpy as np
import pytest

from rex.errors import InstanceError
from rex.problems import CVRPInstance, PCTSPInstance, PCTSPTWInstance, TSPTWInstance, generate
from tests.conftest import feasible_route


@pytest.mark.parametrize(
    ("problem", "node_dim", "state_dim"),
    [("tsp", 2, 0), ("tsptw", 4, 1), ("pctsp", 4, 2), ("pctsptw", 6, 3), ("cvrp", 3, 1)],
)
def test_feature_shapes_and_dtype(problem, node_dim, state_dim, rng):
    """Node and state features have each problem's width, a row per node and per edge, float32."""
    inst = generate(problem, 20, 4)
    route = feasible_route(inst, rng, 4)
    if inst.multi_vehicle:
        route = route[: route.index(0, 1) + 1]  # first vehicle only
    nodes, states = inst.node_features(), inst.state_features(route)
    assert nodes.shape == (21, node_dim) and nodes.dtype == np.float32
    assert states.shape == (len(route) - 1, state_dim) and states.dtype == np.float32


def test_tsptw_windows_clamped_and_scaled_over_customers():
    """TSPTW windows are clamped at 0 and scaled over the customers' range, the depot alike."""
    windows = [[0, 100], [-2, 4], [3, 8], [1, 6]]
    inst = TSPTWInstance(coords=[[0, 0], [0, 1], [1, 1], [1, 0]], windows=windows)
    features = inst.node_features()
    # customers' clamped values span [0, 8]; the depot is scaled the same way
    assert features[1:, 2:] == pytest.approx(np.array([[0, 0.5], [3 / 8, 1], [1 / 8, 6 / 8]]))
    assert features[0, 2:].tolist() == pytest.approx([0, 100 / 8])


def test_tsptw_state_is_scaled_service_start_of_the_edge_tail():
    """A TSPTW edge's state is its tail's service start, scaled as the windows are."""
    inst, tour = TSPTWInstance.generate(20, 2, with_tour=True)
    states, _ = inst.walk(tour)
    customer = np.clip(inst.windows[1:], 0, None)
    low, high = customer.min(), customer.max()
    expected = (states.time[:-1] - low) / (high - low)
    assert inst.state_features(tour)[:, 0] == pytest.approx(expected.astype(np.float32))


def test_pctsp_state_is_prize_so_far_and_penalty_still_open():
    """A PCTSP edge's state is the prize collected so far and the penalty still open."""
    inst = PCTSPInstance.generate(20, 1)
    route = (0, 5, 9, 2, 0)
    features = inst.state_features(route)
    assert features[0].tolist() == pytest.approx([0.0, inst.penalties[1:].sum()])
    assert features[2, 0] == pytest.approx(inst.prizes[[5, 9]].sum())
    assert features[2, 1] == pytest.approx(inst.penalties[1:].sum() - inst.penalties[[5, 9]].sum())


def test_pctsptw_node_features_are_prizes_then_scaled_windows():
    """PCTSPTW node features are the prizes, then the windows scaled to [0, 1]."""
    inst = PCTSPTWInstance.generate(20, 1)
    features = inst.node_features()
    assert features[:, 2].tolist() == pytest.approx(inst.prizes.astype(np.float32).tolist())
    assert features[1:, 4:].min() == pytest.approx(0) and features[1:, 4:].max() == pytest.approx(1)


def test_cvrp_features_are_demand_share_and_remaining_capacity():
    """CVRP features are each demand's share of capacity and the capacity left per edge."""
    inst = CVRPInstance(coords=[[0, 0], [0, 1], [1, 1], [1, 0]], demands=[0, 4, 5, 3], capacity=10)
    assert inst.node_features()[:, 2].tolist() == pytest.approx([0, 0.4, 0.5, 0.3])
    assert inst.state_features((0, 1, 3, 0))[:, 0].tolist() == pytest.approx([1.0, 0.6, 0.3])


def test_matrix_instance_has_no_coordinate_features():
    """An instance without coordinates has no features, and says so."""
    inst = TSPTWInstance(travel_time=np.ones((3, 3)) - np.eye(3), windows=[[0, 9]] * 3)
    with pytest.raises(InstanceError, match="features need coords"):
        inst.node_features()
