"""What every routing problem shares: the instance base class, routes, and evaluations.

Conventions (docs/architecture.md):

- node 0 is the depot, nodes ``1..N`` are the customers, so an instance has
  ``N + 1`` nodes for every problem;
- a route is a sequence of node ids that starts and ends at the depot;
- a *solution* is a tuple of routes (one per vehicle; one for the
  single-vehicle problems);
- a *prefix* is the beginning of the flat route: for CVRP the vehicles'
  routes joined at the depot, e.g. ``(0, 4, 2, 0, 5)`` is vehicle 1 done
  (0-4-2-0) and vehicle 2 started (0-5).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, ClassVar

import numpy as np

from rex.errors import InstanceError, RouteError
from rex.problems.coords_scale import unit_square
from rex.problems.timing import earliest_transit, reachable_after, window_feature_scale
from rex.problems.validation import FEASIBILITY_TOLERANCE as FEASIBILITY_TOLERANCE  # re-exported
from rex.problems.validation import Violation, as_array

Route = tuple[int, ...]
Routes = tuple[Route, ...]


def make_rng(seed: int) -> np.random.Generator:
    """Return the random stream of one instance.

    Each instance owns its stream, so instance ``i`` of a dataset depends only
    on its own seed, never on which worker made it or what was drawn before.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InstanceError(f"seed must be a non-negative integer, got {seed!r}")
    return np.random.default_rng(int(seed))


#: Largest instance (nodes, depot included): its float64 distance matrix alone takes
#: 800 MB and the solvers' integer copies as much again. Practical sizes per solver are
#: far smaller (README, "Practical sizes").
MAX_NODES = 10_001


def check_size(nodes: int) -> None:
    """Refuse instances whose matrices cannot fit in memory, before allocating them."""
    if nodes > MAX_NODES:
        gib = nodes * nodes * 8 / 2**30
        raise InstanceError(
            f"{nodes - 1} customers need a {nodes}x{nodes} distance matrix ({gib:.1f} GiB per "
            f"copy); at most {MAX_NODES - 1} customers are supported"
        )


def route_ids(route, index: int = 0) -> tuple[int, ...]:
    """One route's node ids, refusing what only looks like one (1.5, True, "3", None)."""
    if isinstance(route, str | bytes | dict) or not isinstance(route, Sequence | np.ndarray):
        raise RouteError(f"route {index} must be a list of node ids, got {route!r}")
    ids = []
    for value in route:
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
            raise RouteError(
                f"route {index}: node ids are integers, got {value!r} in {list(route)}"
            )
        ids.append(int(value))
    return tuple(ids)


def check_customers(customers: int) -> int:
    """Validate a customer count ``N`` (the depot is extra)."""
    if isinstance(customers, bool) or not isinstance(customers, int | np.integer) or customers < 1:
        raise InstanceError(f"customers must be a positive integer, got {customers!r}")
    check_size(int(customers) + 1)
    return int(customers)


def interpolate_table(table: dict[int, float], customers: int) -> float:
    """Piecewise-linear value of a per-size parameter table at ``customers``.

    The reference defines some parameters only for N in {20, 50, 100}; between
    those sizes we interpolate, outside them we hold the nearest end value.
    """
    sizes = sorted(table)
    return float(np.interp(customers, sizes, [table[s] for s in sizes]))


# --------------------------------------------------------------------------- arrays


def euclidean_matrix(coords: np.ndarray) -> np.ndarray:
    """Pairwise Euclidean distances of ``(n, 2)`` coordinates."""
    diff = coords[:, None, :] - coords[None, :, :]
    return np.sqrt((diff**2).sum(axis=-1))


# --------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class RouteStates:
    """The per-step global state along one route (the paper's S_(π_t, t)).

    Entry ``i`` of every array is the state right after serving ``route[i]``
    (the depot at ``i = 0``); edge ``t`` (1-based, ``route[t-1] -> route[t]``)
    is taken in state ``i = t - 1``. Arrays a problem has no use for are None.

    Attributes
    ----------
    route : tuple of int
        The node sequence the states belong to.
    length : numpy.ndarray
        Travelled distance (or travel time for matrix instances) up to ``route[i]``.
    arrival, time : numpy.ndarray or None
        Arrival time at ``route[i]`` and service start (arrival plus waiting).
    prize : numpy.ndarray or None
        Prize collected up to and including ``route[i]``.
    penalty : numpy.ndarray or None
        Total penalty of the customers not in ``route[: i + 1]``.
    remaining_capacity : numpy.ndarray or None
        Vehicle capacity left after serving ``route[i]``.
    """

    route: Route
    length: np.ndarray
    arrival: np.ndarray | None = None
    time: np.ndarray | None = None
    prize: np.ndarray | None = None
    penalty: np.ndarray | None = None
    remaining_capacity: np.ndarray | None = None

    @property
    def waiting(self) -> np.ndarray | None:
        """Time spent waiting for each window to open (None without windows)."""
        if self.time is None or self.arrival is None:
            return None
        return self.time - self.arrival

    def at(self, index: int) -> dict[str, float]:
        """The state after ``route[index]`` as plain floats (for JSON)."""
        names = ("length", "arrival", "time", "prize", "penalty", "remaining_capacity")
        return {
            name: float(getattr(self, name)[index])
            for name in names
            if getattr(self, name) is not None
        }


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Objective, feasibility and per-step states of a solution.

    Attributes
    ----------
    objective : float
        Route length, plus the penalties of unvisited customers for the
        prize-collecting problems.
    length : float
        Total travelled distance (travel time for matrix instances).
    feasible : bool
        Whether every constraint holds.
    violation : Violation or None
        The first violated constraint when infeasible.
    states : tuple of RouteStates
        One per vehicle route.
    unvisited : tuple of int
        Customers that appear in no route.
    """

    objective: float
    length: float
    feasible: bool
    violation: Violation | None
    states: tuple[RouteStates, ...]
    unvisited: tuple[int, ...]
    extras: dict[str, float] = field(default_factory=dict)


# --------------------------------------------------------------------------- routes


def parse_route_text(text: str) -> tuple[int, ...]:
    """Parse ``"0,4,2,0"`` into node ids, with an error naming a bad item."""
    items = [item.strip() for item in text.split(",") if item.strip()]
    nodes = []
    for item in items:
        try:
            nodes.append(int(item))
        except ValueError:
            raise RouteError(f"route item {item!r} is not a node id (expected integers)") from None
    if not nodes:
        raise RouteError(f"route {text!r} names no node")
    return tuple(nodes)


def split_flat_route(flat: Sequence[int]) -> Routes:
    """Split a flat route with depot visits between vehicles into vehicle routes.

    ``(0, 4, 2, 0, 5, 1, 0)`` becomes ``((0, 4, 2, 0), (0, 5, 1, 0))``.
    """
    flat = tuple(int(v) for v in flat)
    if len(flat) < 2 or flat[0] != 0 or flat[-1] != 0:
        raise RouteError(f"a flat route must start and end at the depot 0, got {list(flat)}")
    routes, current = [], [0]
    for node in flat[1:]:
        current.append(node)
        if node == 0:
            if len(current) > 2:
                routes.append(tuple(current))
            current = [0]
    return tuple(routes) if routes else ((0, 0),)


def join_routes(routes: Iterable[Sequence[int]]) -> tuple[int, ...]:
    """Join vehicle routes into one flat route (inverse of :func:`split_flat_route`)."""
    flat: list[int] = [0]
    for route in routes:
        flat.extend(int(v) for v in route[1:])
    return tuple(flat)


def prefix_segments(prefix: Sequence[int]) -> list[tuple[int, ...]]:
    """Vehicle pieces of a flat prefix: its closed routes, then the open last one.

    ``(0, 4, 2, 0, 5)`` gives ``[(0, 4, 2, 0), (0, 5)]``; ``(0, 4, 0)`` gives
    ``[(0, 4, 0)]``; ``(0,)`` gives ``[(0,)]``.
    """
    segments, current = [], [0]
    for node in tuple(prefix)[1:]:
        current.append(int(node))
        if node == 0:
            segments.append(tuple(current))
            current = [0]
    if len(current) > 1 or not segments:
        segments.append(tuple(current))
    return segments


# --------------------------------------------------------------------------- instances


@dataclass(frozen=True, eq=False, kw_only=True)
class RoutingInstance:
    """Base class of the problem instances.

    Subclasses are frozen dataclasses of numpy arrays, validated on
    construction. Distances are Euclidean between ``coords`` unless a
    ``travel_time`` matrix is given (row = origin, column = destination).

    Parameters
    ----------
    coords : array_like of shape (n, 2), optional
        Node coordinates, depot first. Required unless ``travel_time`` is given.
    travel_time : array_like of shape (n, n), optional
        Travel times; when given it replaces Euclidean distances everywhere.
    """

    problem: ClassVar[str]
    #: every customer must be visited (False for the prize-collecting problems)
    visits_all: ClassVar[bool] = True
    #: one route per vehicle, several vehicles (CVRP)
    multi_vehicle: ClassVar[bool] = False
    #: the per-node array fields of the subclass, for subsetting and serialisation
    node_fields: ClassVar[tuple[str, ...]] = ()
    # ---- what the problem has, declared once (solvers, annotator, model read these)
    #: time windows and service times (arrival by each close, waiting allowed)
    has_windows: ClassVar[bool] = False
    #: prizes, penalties and a prize target
    has_prizes: ClassVar[bool] = False
    #: demands and a vehicle capacity
    has_capacity: ClassVar[bool] = False
    #: edge intention classes, in label order (empty: the problem is not annotated)
    class_names: ClassVar[tuple[str, ...]] = ()
    #: the compared problems of the annotator, in label order (one per class but the last)
    compared: ClassVar[tuple[str, ...]] = ()
    #: classifier input widths: per node, per step (state)
    feature_dims: ClassVar[tuple[int, int] | None] = None
    #: scalar or non-node fields of the subclass
    other_fields: ClassVar[tuple[str, ...]] = ()

    coords: np.ndarray | None = None
    travel_time: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.coords is None and self.travel_time is None:
            raise InstanceError(f"{self.problem} instance needs coords or a travel_time matrix")
        n = None
        if self.coords is not None:
            coords = as_array("coords", self.coords, shape=(None, 2))
            object.__setattr__(self, "coords", coords)
            n = coords.shape[0]
        if self.travel_time is not None:
            matrix = as_array("travel_time", self.travel_time, shape=(n, n), minimum=0.0)
            if matrix.shape[0] != matrix.shape[1]:
                raise InstanceError(f"travel_time must be square, got shape {matrix.shape}")
            object.__setattr__(self, "travel_time", matrix)
            n = matrix.shape[0]
        if n is None or n < 2:
            raise InstanceError(f"an instance needs the depot and at least one customer, got {n}")
        check_size(n)
        self._validate(n)

    def _validate(self, n: int) -> None:
        """Check and normalise the subclass fields (override in subclasses)."""

    def _set(self, name: str, value: np.ndarray) -> None:
        object.__setattr__(self, name, value)

    # ---- sizes and distances

    @property
    def num_nodes(self) -> int:
        """Number of nodes, depot included."""
        source = self.coords if self.coords is not None else self.travel_time
        return int(source.shape[0])

    @property
    def customers(self) -> int:
        """Number of customers ``N`` (the depot is extra)."""
        return self.num_nodes - 1

    @cached_property
    def distances(self) -> np.ndarray:
        """The ``(n, n)`` distance (travel-time) matrix, read-only."""
        matrix = self.travel_time if self.travel_time is not None else euclidean_matrix(self.coords)
        matrix = np.array(matrix, dtype=np.float64)
        matrix.setflags(write=False)
        return matrix

    @cached_property
    def window_scale(self) -> tuple[float, float]:
        """(low, high) of the min-max scaling of window features (computed once per instance)."""

        return window_feature_scale(self.windows)

    @cached_property
    def earliest_transit(self) -> np.ndarray:
        """Least time from leaving each node to reaching each other, through any nodes.

        Service times count (zero where the problem has none); see
        :func:`rex.problems.timing.earliest_transit`.
        """

        service = getattr(self, "service_time", None)
        return earliest_transit(
            self.distances, np.zeros(self.num_nodes) if service is None else service
        )

    @property
    def symmetric(self) -> bool:
        """True when distances are the same in both directions."""
        return self.travel_time is None or bool(np.allclose(self.travel_time, self.travel_time.T))

    # ---- serialisation

    def to_dict(self) -> dict[str, Any]:
        """Arrays of the instance plus its problem name; :meth:`from_dict` inverts it bit-exactly."""
        data: dict[str, Any] = {"problem": self.problem}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is not None:
                data[f.name] = np.array(value, copy=True)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RoutingInstance:
        """Build an instance from :meth:`to_dict` output (unknown keys are an error)."""
        data = dict(data)
        problem = data.pop("problem", cls.problem)
        if isinstance(problem, np.ndarray):
            problem = str(problem)
        if problem != cls.problem:
            raise InstanceError(f"data is a {problem!r} instance, not {cls.problem!r}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InstanceError(
                f"unknown {cls.problem} instance keys {unknown}; expected some of {sorted(names)}"
            )
        missing = sorted(
            f.name
            for f in dataclasses.fields(cls)
            if f.init
            and f.name not in data
            and f.default is dataclasses.MISSING
            and f.default_factory is dataclasses.MISSING
        )
        if missing:
            raise InstanceError(f"{cls.problem} instance data lacks {missing}")
        return cls(**data)

    def same_as(self, other: RoutingInstance) -> bool:
        """Bit-exact equality of problem and every array."""
        if type(self) is not type(other):
            return False
        mine, theirs = self.to_dict(), other.to_dict()
        if mine.keys() != theirs.keys():
            return False
        return all(
            k == "problem"
            or (mine[k].dtype == theirs[k].dtype and np.array_equal(mine[k], theirs[k]))
            for k in mine
        )

    def subset(self, nodes: Sequence[int]) -> RoutingInstance:
        """The instance restricted to ``nodes`` (the depot 0 must come first), renumbered 0..k-1.

        Used by the annotator to build the compared problem on the kept nodes.
        """
        nodes = np.asarray(nodes, dtype=np.int64)
        if nodes.size == 0 or nodes[0] != 0:
            raise RouteError(f"a subset must start with the depot 0, got {nodes.tolist()}")
        if (
            len(set(nodes.tolist())) != nodes.size
            or nodes.max() >= self.num_nodes
            or nodes.min() < 0
        ):
            raise RouteError(
                f"subset nodes must be distinct ids in [0, {self.num_nodes}), got {nodes.tolist()}"
            )
        data = self.to_dict()
        data.pop("problem")
        for name in ("coords", *self.node_fields):
            if name in data:
                data[name] = data[name][nodes]
        if "travel_time" in data:
            data["travel_time"] = data["travel_time"][np.ix_(nodes, nodes)]
        return self._rebuild_subset(data)

    def _rebuild_subset(self, data: dict[str, Any]) -> RoutingInstance:
        return type(self)(**data)

    # ---- routes

    def check_routes(self, routes: Sequence[Sequence[int]]) -> Routes:
        """Validate the structure of a solution and return it as tuples.

        Raises
        ------
        RouteError
            When a route does not start and end at the depot, visits the depot
            in between, names an unknown node, or a customer appears twice.
        """
        if isinstance(routes, np.ndarray) and routes.ndim == 1:
            routes = [routes]
        if isinstance(routes, str | bytes | dict) or not isinstance(routes, Sequence | np.ndarray):
            raise RouteError(f"a solution is a list of routes (lists of node ids), got {routes!r}")
        routes = [route_ids(route, v) for v, route in enumerate(routes)]
        if not routes:
            raise RouteError("a solution needs at least one route")
        if not self.multi_vehicle and len(routes) != 1:
            raise RouteError(f"{self.problem} has one vehicle, got {len(routes)} routes")
        seen: dict[int, int] = {}
        for v, route in enumerate(routes):
            if len(route) < 2 or route[0] != 0 or route[-1] != 0:
                raise RouteError(f"route {v} must start and end at the depot 0, got {list(route)}")
            for node in route[1:-1]:
                self._check_node_id(node, f"route {v}")
                if node == 0:
                    raise RouteError(f"route {v} visits the depot in the middle: {list(route)}")
                if node in seen:
                    raise RouteError(
                        f"customer {node} is visited twice (route {seen[node]} and route {v}); "
                        "a route must be a permutation of distinct customers"
                    )
                seen[node] = v
        return tuple(routes)

    def _check_node_id(self, node: int, where: str) -> None:
        if not 0 <= node < self.num_nodes:
            raise RouteError(
                f"{where} names node {node}, but the instance has nodes 0..{self.num_nodes - 1}"
            )

    def check_prefix(self, prefix: Sequence[int]) -> tuple[int, ...]:
        """Validate a fixed prefix before any solver runs.

        The prefix must start at the depot, name known nodes, repeat no
        customer and break no constraint (window, capacity) on its own.

        Returns
        -------
        tuple of int
            The prefix as a tuple.

        Raises
        ------
        RouteError
            Naming the offending node.
        """
        prefix = tuple(int(v) for v in prefix)
        if not prefix or prefix[0] != 0:
            raise RouteError(f"a prefix must start at the depot 0, got {list(prefix)}")
        seen = set()
        for position, node in enumerate(prefix[1:], start=1):
            self._check_node_id(node, "prefix")
            if node == 0:
                if not self.multi_vehicle and position != len(prefix) - 1:
                    raise RouteError(
                        f"prefix {list(prefix)} returns to the depot at position {position}; "
                        f"{self.problem} has one vehicle"
                    )
                if prefix[position - 1] == 0:
                    raise RouteError(
                        f"prefix {list(prefix)} has an empty vehicle route at position {position}"
                    )
                continue
            if node in seen:
                raise RouteError(f"prefix {list(prefix)} visits node {node} twice")
            seen.add(node)
        for route in prefix_segments(prefix):
            _, violation = self.walk(route)
            if violation is not None:
                raise RouteError(f"prefix {list(prefix)} is infeasible: {violation.message}")
        return prefix

    def prefix_state(self, prefix: Sequence[int]) -> RouteStates:
        """States along the last (open) vehicle route of a valid prefix."""
        prefix = self.check_prefix(prefix)
        last = prefix_segments(prefix)[-1]
        if len(last) > 1 and last[-1] == 0 and self.multi_vehicle:
            last = (0,)
        states, _ = self.walk(last)
        return states

    def open_customers(
        self, routes: Sequence[Sequence[int]], vehicle: int, step: int
    ) -> np.ndarray:
        """Customers still open to ``routes[vehicle]`` after its first ``step`` nodes.

        Not in this vehicle's prefix; then, by what the problem has: not
        served by an earlier vehicle and fitting the remaining load
        (capacity), and reachable before their window closes by some order
        (windows; the shortest-path relaxation of
        :func:`rex.problems.timing.reachable`, true on any travel-time matrix).
        The annotator's kept set, the counterfactual's alternatives and the
        solvers' pre-checks all use this one rule.
        """
        route = tuple(routes[vehicle])
        prefix = route[:step]
        served = set(prefix)
        if self.has_capacity:
            served |= {v for r in routes[:vehicle] for v in r}
        candidates = np.array(
            [j for j in range(1, self.num_nodes) if j not in served], dtype=np.int64
        )
        if candidates.size and self.has_windows:
            candidates = candidates[reachable_after(self, prefix, candidates)]
        if candidates.size and self.has_capacity:
            remaining = self.capacity - int(self.demands[list(prefix)].sum())
            candidates = candidates[self.demands[candidates] <= remaining]
        return candidates

    # ---- evaluation

    def walk(self, route: Sequence[int]) -> tuple[RouteStates, Violation | None]:
        """States along a (possibly open) node sequence and its first violation."""
        route = tuple(int(v) for v in route)
        length = np.concatenate(([0.0], np.cumsum(self.distances[route[:-1], route[1:]])))
        return RouteStates(route=route, length=length), None

    def evaluate(self, routes: Sequence[Sequence[int]]) -> Evaluation:
        """Objective, feasibility (first violation named) and per-step states.

        Parameters
        ----------
        routes : sequence of routes
            The solution; a single route may be passed for one-vehicle problems
            wrapped in a list.

        Raises
        ------
        RouteError
            When the solution is structurally invalid (see :meth:`check_routes`).
        """
        routes = self.check_routes(routes)
        all_states, violation = [], None
        for v, route in enumerate(routes):
            states, route_violation = self.walk(route)
            all_states.append(states)
            if violation is None and route_violation is not None:
                violation = dataclasses.replace(route_violation, vehicle=v)
        visited = {node for route in routes for node in route}
        unvisited = tuple(j for j in range(1, self.num_nodes) if j not in visited)
        if violation is None and self.visits_all and unvisited:
            violation = Violation(
                "coverage", f"customers {list(unvisited)} are not visited", node=unvisited[0]
            )
        length = float(sum(s.length[-1] for s in all_states))
        objective, extras, extra_violation = self._objective(routes, length, unvisited)
        if violation is None:
            violation = extra_violation
        return Evaluation(
            objective=objective,
            length=length,
            feasible=violation is None,
            violation=violation,
            states=tuple(all_states),
            unvisited=unvisited,
            extras=extras,
        )

    def _objective(
        self, routes: Routes, length: float, unvisited: tuple[int, ...]
    ) -> tuple[float, dict[str, float], Violation | None]:
        return length, {}, None

    # ---- classifier inputs

    def node_features(self) -> np.ndarray:
        """Per-node classifier features, float32 of shape ``(n, D)`` (the reference code's definitions)."""
        raise NotImplementedError(f"{self.problem} has no classifier features")

    def state_features(self, route: Sequence[int]) -> np.ndarray:
        """Per-step state features ``(T, D_st)`` for the ``T`` edges of one vehicle route."""
        raise NotImplementedError(f"{self.problem} has no classifier features")

    @classmethod
    def features_of_many(
        cls, instances: Sequence[RoutingInstance], routes: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Classifier features of many instances of one size, one route of equal length each.

        Parameters
        ----------
        instances
            ``B`` instances of this class with the same number of nodes.
        routes
            ``(B, T + 1)`` node ids, row ``b`` a route on ``instances[b]``.

        Returns
        -------
        nodes : numpy.ndarray
            ``(B, n, D)`` float32, row ``b`` equal to ``instances[b].node_features()``.
        states : numpy.ndarray
            ``(B, T, D_st)`` float32, row ``b`` equal to
            ``instances[b].state_features(routes[b])``.

        Problems whose walk vectorises over instances override this; the default
        stacks the one-instance features.
        """
        nodes = np.stack([instance.node_features() for instance in instances])
        states = np.stack(
            [
                instance.state_features(route)
                for instance, route in zip(instances, routes, strict=True)
            ]
        )
        return nodes, states

    def _coords_for_features(self) -> np.ndarray:
        """The coordinates the classifier reads (:func:`rex.problems.coords_scale.unit_square`)."""
        if self.coords is None:
            raise InstanceError(
                f"{self.problem} classifier features need coords; this instance has only a matrix"
            )
        return unit_square(self.coords)
