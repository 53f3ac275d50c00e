"""Classifier inputs of many instances at once: one vectorised walk per problem, size and length.

:func:`rex.model.examples_from_routes` walks one route in Python; at 10K
routes that walk was a third of end-to-end classification. Here the
single-route instances are grouped by problem, node count and route length,
and each group's features come from one
:meth:`~rex.problems.base.RoutingInstance.features_of_many` call (vectorised
over the group where the problem provides it). Instances with several
vehicle routes (CVRP) take the one-instance path.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

import numpy as np

from rex.errors import RexError
from rex.model.inputs import RouteExample, examples_from_routes
from rex.problems.base import RoutingInstance


def examples_from_many(
    instances: Sequence[RoutingInstance],
    routes: Sequence[Sequence[Sequence[int]]],
    labels: Sequence[Sequence[Sequence[int]]] | None = None,
    *,
    join_vehicles: bool = True,
) -> list[RouteExample]:
    """Classifier inputs of ``routes[i]`` on ``instances[i]`` for every ``i``.

    Equal, example by example, to ``examples_from_routes(instances[i], routes[i],
    labels[i], join_vehicles=join_vehicles)``, and faster on many single-route
    instances.

    Parameters
    ----------
    instances
        The instances, any problems and sizes mixed.
    routes
        Per instance, its vehicle routes (each a sequence of node ids).
    labels
        Per instance, per route, one label per edge; ``None`` for inference.
    join_vehicles
        As for :func:`rex.model.examples_from_routes`.
    """
    if len(routes) != len(instances):
        raise RexError(f"{len(routes)} route sets for {len(instances)} instances")
    if labels is not None and len(labels) != len(instances):
        raise RexError(f"{len(labels)} label sets for {len(instances)} instances")
    out: list[RouteExample | None] = [None] * len(instances)
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, (instance, vehicle_routes) in enumerate(zip(instances, routes, strict=True)):
        if len(vehicle_routes) == 1 and len(vehicle_routes[0]) >= 2:
            key = (type(instance), instance.num_nodes, len(vehicle_routes[0]))
            groups[key].append(i)
        else:  # several vehicles, or a route the one-instance path will refuse with its reason
            out[i] = examples_from_routes(
                instance,
                vehicle_routes,
                None if labels is None else labels[i],
                join_vehicles=join_vehicles,
            )
    for (kind, nodes, length), members in groups.items():
        route_array = np.array([routes[i][0] for i in members], dtype=np.int64)
        _check_nodes(route_array, nodes, members)
        group_labels = _group_labels(labels, members, length - 1)
        node_features, state_features = kind.features_of_many(
            [instances[i] for i in members], route_array
        )
        for row, i in enumerate(members):
            out[i] = RouteExample(
                node_features[row],
                (route_array[row, :-1],),
                (route_array[row, 1:],),
                (state_features[row],),
                None if group_labels is None else (group_labels[row],),
            )
    return out


def _check_nodes(route_array: np.ndarray, nodes: int, members: list[int]) -> None:
    bad = (route_array < 0) | (route_array >= nodes)
    if bad.any():
        row, position = (int(v) for v in np.argwhere(bad)[0])
        raise RexError(
            f"instance {members[row]}: route {route_array[row].tolist()} has node "
            f"{int(route_array[row, position])} at position {position}; "
            f"expected ids 0..{nodes - 1}"
        )


def _group_labels(labels, members: list[int], edges: int) -> np.ndarray | None:
    if labels is None:
        return None
    for i in members:
        if len(labels[i]) != 1 or len(labels[i][0]) != edges:
            given = [len(r) for r in labels[i]]
            raise RexError(
                f"instance {i}: 1 route of {edges} edges but label sequences of lengths {given}"
            )
    return np.array([labels[i][0] for i in members], dtype=np.int64)
