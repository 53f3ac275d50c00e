"""Prize and penalty logic shared by PCTSP and PCTSPTW.

The vehicle collects the prize of every customer it visits and pays the
penalty of every customer it skips; the collected prize must reach
``min_prize``. The depot's own prize and penalty are ignored (it is always
visited).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rex.errors import InstanceError
from rex.problems.base import FEASIBILITY_TOLERANCE, Violation, as_array, interpolate_table
from rex.problems.coords_scale import unit_square_extent

# The reference code's tables, interpolated for other N.
MAX_LENGTH_BY_SIZE = {20: 2.0, 50: 3.0, 100: 4.0}
PENALTY_FACTOR = 3.0


def max_length_for(customers: int) -> float:
    """The reference's tour-length budget ``K`` (2, 3, 4 for N = 20, 50, 100)."""
    return interpolate_table(MAX_LENGTH_BY_SIZE, customers)


def draw_prizes(
    rng: np.random.Generator, customers: int, *, penalty_factor: float = PENALTY_FACTOR
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Penalties ``U(0, 3K/N)`` and prizes ``U(0, 4/N)`` (depot 0), and ``min_prize``.

    Returns
    -------
    prizes, penalties, min_prize, max_length
    """
    n = customers + 1
    max_length = max_length_for(customers)
    penalties = rng.uniform(size=n) * max_length * penalty_factor / customers
    prizes = rng.uniform(size=n) * 4.0 / customers
    prizes[0] = penalties[0] = 0.0
    min_prize = min(float(prizes.sum()), 1.0)
    return prizes, penalties, min_prize, max_length


def validate_prize_fields(instance, n: int) -> None:
    """Check prizes, penalties and min_prize of a PC instance (sets normalised values)."""
    instance._set("prizes", as_array("prizes", instance.prizes, shape=(n,), minimum=0.0))
    instance._set("penalties", as_array("penalties", instance.penalties, shape=(n,), minimum=0.0))
    min_prize = as_array("min_prize", instance.min_prize, shape=(), minimum=0.0)
    total = float(instance.prizes[1:].sum())
    if float(min_prize) > total + FEASIBILITY_TOLERANCE:
        raise InstanceError(
            f"min_prize {float(min_prize):.6g} exceeds the total customer prize {total:.6g}; "
            "no route can collect it"
        )
    instance._set("min_prize", float(min_prize))


def customer_values(values: np.ndarray) -> np.ndarray:
    """``values`` with the depot's entry zeroed."""
    out = np.array(values, dtype=np.float64)
    out[0] = 0.0
    return out


def prize_states(
    route: Sequence[int], prizes: np.ndarray, penalties: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Collected prize and remaining penalty after each position of ``route``."""
    route = np.asarray(route, dtype=np.int64)
    prizes, penalties = customer_values(prizes), customer_values(penalties)
    collected = np.cumsum(prizes[route])
    # a node revisited (only the closing depot) must not be subtracted twice
    first_visit = np.ones(len(route), dtype=bool)
    first_visit[-1] = len(route) == 1 or route[-1] not in route[:-1]
    remaining = penalties.sum() - np.cumsum(np.where(first_visit, penalties[route], 0.0))
    return collected, remaining


def prize_states_many(
    routes: np.ndarray, prizes: np.ndarray, penalties: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`prize_states` of ``B`` routes ``(B, T + 1)`` on stacked ``(B, n)`` prizes, penalties.

    The same cumulative sums row by row, so the same values.
    """
    prizes, penalties = np.array(prizes, dtype=np.float64), np.array(penalties, dtype=np.float64)
    prizes[:, 0] = penalties[:, 0] = 0.0
    rows = np.arange(routes.shape[0])[:, None]
    collected = np.cumsum(prizes[rows, routes], axis=1)
    first_visit = np.ones(routes.shape, dtype=bool)
    first_visit[:, -1] = (routes[:, :-1] != routes[:, -1:]).all(axis=1)
    visited_penalty = np.where(first_visit, penalties[rows, routes], 0.0)
    remaining = penalties.sum(axis=1)[:, None] - np.cumsum(visited_penalty, axis=1)
    return collected, remaining


def prize_frame(instance) -> tuple[float, float]:
    """What the classifier divides prizes and penalties by: ``(prize, penalty)`` divisors.

    Every generated instance asks for a ``min_prize`` of at most 1 in the unit square, and
    so did every route a classifier was trained on; both divisors are then 1.0 and its
    features do not move. An instance in other units is read in those: prizes relative to a
    ``min_prize`` above 1 (which then reads as 1), penalties, which are paid in travel
    cost, divided by what its coordinates are
    (:func:`rex.problems.coords_scale.unit_square_extent`).
    """
    prize = instance.min_prize if instance.min_prize > 1.0 else 1.0
    penalty = 1.0 if instance.coords is None else unit_square_extent(instance.coords)
    return prize, penalty


def prize_node_columns(instance) -> tuple[np.ndarray, np.ndarray]:
    """Prizes and penalties per node as the classifier reads them (:func:`prize_frame`)."""
    prize, penalty = prize_frame(instance)
    return instance.prizes / prize, instance.penalties / penalty


def prize_state_columns(instance, collected: np.ndarray, remaining: np.ndarray) -> np.ndarray:
    """``[P_t, B_t]`` per edge from the walk's prize states, read as :func:`prize_frame` says."""
    prize, penalty = prize_frame(instance)
    return np.column_stack([collected[:-1] / prize, remaining[:-1] / penalty])


def prize_features_many(instances: Sequence, routes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Prizes and penalties per node ``(B, n, 2)`` and ``[P_t, B_t]`` per step ``(B, T, 2)``.

    The node and state columns PCTSP and PCTSPTW share, for instances of one size, read as
    :func:`prize_frame` says (the same values as the one-route columns).
    """
    prizes = np.stack([instance.prizes for instance in instances])
    penalties = np.stack([instance.penalties for instance in instances])
    collected, remaining = prize_states_many(routes, prizes, penalties)
    frames = np.array([prize_frame(instance) for instance in instances])
    prize, penalty = frames[:, 0, None], frames[:, 1, None]
    nodes = np.stack([prizes / prize, penalties / penalty], axis=2)
    return nodes, np.stack([collected[:, :-1] / prize, remaining[:, :-1] / penalty], axis=2)


def prize_objective(
    length: float,
    unvisited: tuple[int, ...],
    prizes: np.ndarray,
    penalties: np.ndarray,
    min_prize: float,
) -> tuple[float, dict[str, float], Violation | None]:
    """Objective (length + unvisited penalties), extras and the min-prize violation."""
    penalty = float(customer_values(penalties)[list(unvisited)].sum()) if unvisited else 0.0
    visited = np.setdiff1d(np.arange(1, len(prizes)), np.asarray(unvisited, dtype=np.int64))
    prize = float(prizes[visited].sum())
    violation = None
    if prize < min_prize - FEASIBILITY_TOLERANCE:
        violation = Violation(
            "min_prize", f"collected prize {prize:.6g} is below min_prize {min_prize:.6g}"
        )
    return length + penalty, {"prize": prize, "penalty": penalty}, violation


def cap_min_prize(data: dict) -> dict:
    """Subset data with ``min_prize`` capped at what the subset's customers still offer."""
    data["min_prize"] = min(float(data["min_prize"]), float(np.asarray(data["prizes"])[1:].sum()))
    return data
