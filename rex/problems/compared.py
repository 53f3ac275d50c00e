"""The compared problems behind edge intentions, as each problem declares them.

An edge's intention is found by solving simpler problems on the nodes still open at its
step (the *compared problems*: TSP, TSPTW, PCTSP) and asking which of them takes the same
edge. Which problems a problem is compared with, and which class an agreement with each
gives, are problem rules: they live here, read from the problem classes
(``class_names``, ``compared``), and the annotator only applies them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rex.errors import UnsupportedError, check_choice
from rex.problems.base import RoutingInstance
from rex.problems.pctsp import PCTSPInstance
from rex.problems.prizes import cap_min_prize
from rex.problems.registry import PROBLEMS
from rex.problems.tsp import TSPInstance
from rex.problems.tsptw import TSPTWInstance

#: each problem's class names, in label order (problems without intentions are absent)
CLASS_NAMES: dict[str, tuple[str, ...]] = {
    name: cls.class_names for name, cls in PROBLEMS.items() if cls.class_names
}
#: each problem's compared problems, in the order they are tried
COMPARED: dict[str, tuple[str, ...]] = {
    name: cls.compared for name, cls in PROBLEMS.items() if cls.compared
}
#: the class an edge gets when it agrees with a compared problem (and none before it)
AGREEMENT_CLASS = {"tsp": "route_length", "tsptw": "time_window", "pctsp": "prize_penalty"}
#: what a PCTSPTW edge is compared with after the TSP: the paper's TSPTW, or the reference
#: code's PCTSP over the reachable nodes
PCTSPTW_COMPARED = ("tsptw", "pctsp")


def check_pctsptw_compared(kind: str) -> None:
    """Raise :class:`UnsupportedError` naming ``kind`` unless it is one of :data:`PCTSPTW_COMPARED`."""
    check_choice(kind, PCTSPTW_COMPARED, "unknown PCTSPTW compared problem", UnsupportedError)


@dataclass(frozen=True)
class Comparison:
    """The compared problems of one problem's edges and the label each agreement gives.

    Attributes
    ----------
    kinds : tuple of str
        Compared problems in the order they are tried (``tsp``, ``tsptw``, ``pctsp``).
    labels : tuple of int
        The label of an edge that agrees with ``kinds[k]`` (and with none before it).
    otherwise : int
        The label of an edge that agrees with none of them.
    """

    kinds: tuple[str, ...]
    labels: tuple[int, ...]
    otherwise: int


def comparison(problem: str, pctsptw_compared: str = "tsptw") -> Comparison:
    """The compared problems of ``problem``'s edges under the chosen PCTSPTW rule.

    The class of an agreement is :data:`AGREEMENT_CLASS`'s; an edge that agrees with no
    compared problem gets the one class no compared problem gives.
    """
    check_pctsptw_compared(pctsptw_compared)
    names = CLASS_NAMES[problem]
    kinds = COMPARED[problem]
    if problem == "pctsptw":  # the one problem with two label rules
        kinds = ("tsp", pctsptw_compared)
    labels = tuple(names.index(AGREEMENT_CLASS[kind]) for kind in kinds)
    (otherwise,) = set(range(len(names))) - set(labels)
    return Comparison(kinds, labels, otherwise)


def compared_instance(instance: RoutingInstance, kept: np.ndarray, kind: str) -> RoutingInstance:
    """The compared problem ``kind`` (``tsp``, ``tsptw``, ``pctsp``) on the kept nodes, renumbered.

    The ``pctsp`` of a PCTSPTW instance drops the windows and keeps prizes,
    penalties and the minimum prize (capped at what the kept nodes offer).
    """
    sub = {"coords": None if instance.coords is None else instance.coords[kept]}
    if instance.travel_time is not None:
        sub["travel_time"] = instance.travel_time[np.ix_(kept, kept)]
    if kind == "tsp":
        return TSPInstance(**sub)
    if kind == "pctsp":
        prizes = {"prizes": instance.prizes[kept], "penalties": instance.penalties[kept]}
        return PCTSPInstance(**cap_min_prize({**sub, **prizes, "min_prize": instance.min_prize}))
    return TSPTWInstance(
        **sub, windows=instance.windows[kept], service_time=instance.service_time[kept]
    )
