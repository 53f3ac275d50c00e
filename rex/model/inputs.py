"""Classifier inputs: one example per vehicle route, batched with the graph encoded once.

A batch holds each *instance's* node features once (``graphs``), and for each
vehicle route the index of its graph, the tail and head node of every edge,
the state at every step and the labels. A CVRP instance with three vehicles
is one graph and three routes, so the encoder runs once for it, not once per
route or (as the reference did) once per step.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from rex.errors import RexError
from rex.problems.base import RoutingInstance

IGNORE = -100  # label of a padded step: no loss, no metric


@dataclass(frozen=True)
class RouteExample:
    """One instance with its vehicle routes as arrays (labels optional, for inference)."""

    node_features: np.ndarray  # (n, D)
    tails: tuple[np.ndarray, ...]  # per route (T,)
    heads: tuple[np.ndarray, ...]  # per route (T,)
    states: tuple[np.ndarray, ...]  # per route (T, D_st)
    labels: tuple[np.ndarray, ...] | None = None  # per route (T,)
    #: vehicle routes joined into one sequence: each vehicle's edge count, in order
    pieces: tuple[int, ...] | None = None

    def split(self, values: np.ndarray) -> list[np.ndarray]:
        """Per-vehicle-route parts of one sequence's per-step ``values`` (joined or not)."""
        if self.pieces is None:
            return [values]
        bounds = np.cumsum((0, *self.pieces))
        return [values[a:b] for a, b in itertools.pairwise(bounds)]


def examples_from_routes(
    instance: RoutingInstance,
    routes: Sequence[Sequence[int]],
    labels: Sequence[Sequence[int]] | None = None,
    *,
    join_vehicles: bool = True,
) -> RouteExample:
    """Classifier inputs of ``routes`` on ``instance``.

    One sequence per vehicle route, or (``join_vehicles``, several vehicles)
    one sequence of all of them in order, the vehicles' lengths in ``pieces``.
    """
    routes = [tuple(int(v) for v in r) for r in routes]
    if labels is not None and len(labels) != len(routes):
        raise RexError(f"{len(labels)} label sequences for {len(routes)} routes")
    tails, heads, states, label_arrays = [], [], [], []
    for i, route in enumerate(routes):
        if len(route) < 2:
            raise RexError(f"route {i} {list(route)} has no edge")
        tails.append(np.asarray(route[:-1], dtype=np.int64))
        heads.append(np.asarray(route[1:], dtype=np.int64))
        states.append(instance.state_features(route))
        if labels is not None:
            if len(labels[i]) != len(route) - 1:
                raise RexError(f"route {i} has {len(route) - 1} edges but {len(labels[i])} labels")
            label_arrays.append(np.asarray(labels[i], dtype=np.int64))
    if join_vehicles and len(routes) > 1:
        return RouteExample(
            instance.node_features(),
            (np.concatenate(tails),),
            (np.concatenate(heads),),
            (np.concatenate(states),),
            (np.concatenate(label_arrays),) if labels is not None else None,
            pieces=tuple(len(t) for t in tails),
        )
    return RouteExample(
        instance.node_features(),
        tuple(tails),
        tuple(heads),
        tuple(states),
        tuple(label_arrays) if labels is not None else None,
    )


@dataclass
class RouteBatch:
    """Padded tensors of a batch of routes.

    Attributes
    ----------
    graphs : (G, n_max, D) float
    node_mask : (G, n_max) bool, True on real nodes
    route_graph : (B,) long, the graph of each route
    tails, heads : (B, T_max) long, edge end nodes (0 on padding)
    states : (B, T_max, D_st) float
    step_mask : (B, T_max) bool, True on real steps
    labels : (B, T_max) long, ``IGNORE`` on padding (all ``IGNORE`` without labels)
    """

    graphs: torch.Tensor
    node_mask: torch.Tensor
    route_graph: torch.Tensor
    tails: torch.Tensor
    heads: torch.Tensor
    states: torch.Tensor
    step_mask: torch.Tensor
    labels: torch.Tensor

    def to(self, device) -> RouteBatch:
        """The same batch on ``device``."""
        return RouteBatch(*(getattr(self, f).to(device) for f in self.__dataclass_fields__))

    @property
    def num_routes(self) -> int:
        """B."""
        return int(self.route_graph.shape[0])


def collate(examples: Sequence[RouteExample]) -> RouteBatch:
    """Pad a list of examples into one ``RouteBatch`` (post-padding, as the decoder is causal)."""
    if not examples:
        raise RexError("cannot collate an empty batch")
    n_max = max(e.node_features.shape[0] for e in examples)
    width = examples[0].node_features.shape[1]
    graphs = np.zeros((len(examples), n_max, width), dtype=np.float32)
    node_mask = np.zeros((len(examples), n_max), dtype=bool)
    route_graph, tails, heads, states, labels = [], [], [], [], []
    for g, e in enumerate(examples):
        n = e.node_features.shape[0]
        graphs[g, :n] = e.node_features
        node_mask[g, :n] = True
        route_graph += [g] * len(e.tails)
        tails += e.tails
        heads += e.heads
        states += e.states
        labels += e.labels if e.labels is not None else [None] * len(e.tails)
    steps = max(len(t) for t in tails)
    b, state_dim = len(tails), states[0].shape[1]
    tail_arr = np.zeros((b, steps), dtype=np.int64)
    head_arr = np.zeros((b, steps), dtype=np.int64)
    state_arr = np.zeros((b, steps, state_dim), dtype=np.float32)
    mask = np.zeros((b, steps), dtype=bool)
    label_arr = np.full((b, steps), IGNORE, dtype=np.int64)
    for i, t in enumerate(tails):
        k = len(t)
        tail_arr[i, :k], head_arr[i, :k], state_arr[i, :k] = t, heads[i], states[i]
        mask[i, :k] = True
        if labels[i] is not None:
            label_arr[i, :k] = labels[i]
    return RouteBatch(
        torch.from_numpy(graphs),
        torch.from_numpy(node_mask),
        torch.tensor(route_graph, dtype=torch.long),
        torch.from_numpy(tail_arr),
        torch.from_numpy(head_arr),
        torch.from_numpy(state_arr),
        torch.from_numpy(mask),
        torch.from_numpy(label_arr),
    )
