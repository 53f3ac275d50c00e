"""The edge annotator (the paper's Algorithm 1): every edge of a route gets its intention.

At step ``t`` of a vehicle route ``r`` the edge ``r[t-1] -> r[t]`` is compared
with the *compared problems* of the instance's problem (in label order),
each solved on the *kept* nodes with the prefix ``r[:t]`` fixed. The edge
gets the first class whose compared problem it agrees with, else the last
class.

==========  ================================  =========================  ==========================================
problem     kept nodes (besides the prefix)   compared problems          classes
==========  ================================  =========================  ==========================================
tsptw       reachable in time                 TSP                        route_length, time_window
pctsp       every node (reference)            TSP                        route_length, prize_penalty
pctsptw     reachable in time                 TSP, TSPTW (the paper)     route_length, time_window, prize_penalty
cvrp        not served by an earlier vehicle  TSP                        route_length, capacity
            and fitting the remaining load
==========  ================================  =========================  ==========================================

The CVRP row is rex's rule (``kept_rule="unserved"``). The reference code
keeps the customers *other* vehicles served too, when they fit the remaining
load (``kept_rule="reference"``): each vehicle is then labelled as
if it were alone, and the class ratio moves from 70.9 : 29.1 to 51.7 : 48.3
(paper Table 2: 56.1 : 43.9; LKH labels of 150 CVRP-20 PyVRP routes).

The PCTSPTW row is the paper's text (``pctsptw_compared="tsptw"``). The
reference code compares with the TSP, then a PCTSP over the reachable nodes
with the windows removed (``pctsptw_compared="pctsp"``): an edge that
agrees with that PCTSP is ``prize_penalty``, one that agrees with neither is
``time_window`` (only the windows explain it), so the class names keep their
meaning under both rules.

*Agrees* depends on the annotator:

- ``exact`` (tie-aware, docs/architecture.md): the edge agrees when it lies on *some*
  optimal continuation, i.e. ``OPT(prefix + edge) == OPT(prefix)`` on the
  integer costs. Labels therefore do not depend on which optimal tour a
  solver returns. A TSPTW compared problem (PCTSPTW) is solved exactly up to
  ``exact_tsptw_max_free`` free nodes and by PyVRP above; when no order
  of the kept nodes meets every window, no edge can agree with it.
- ``lkh``, ``ortools``, ``concorde`` (heuristic, as the paper): the edge
  agrees when the compared route's next node is ``r[t]``; at step 1 of a
  symmetric problem either direction of the compared tour counts (the
  paper's flip rule).

``strategy="fast"`` (default) solves once per step at most: a compared route
that contains the actual edge is optimal for the longer prefix too
(principle of optimality), so while the kept set is unchanged the next step
reuses it, and a value computed for step ``t + 1`` is the one step ``t``
needed. A heuristic annotator's new solve starts from its last compared route
when the solver can use one (PyVRP for TSPTW: fewer iterations for the same
labels). ``strategy="per_step"`` re-solves everything from scratch at every step
(the paper's method), kept as the baseline the fast path is checked against.
"""

from rex.annotate.base import STRATEGIES, Annotator
from rex.annotate.exact import ExactAnnotator
from rex.annotate.heuristic import HeuristicAnnotator
from rex.annotate.kept import KEPT_RULES, check_kept_rule, kept_nodes
from rex.annotate.labelling import annotate, annotate_visited
from rex.annotate.labels import AnnotationError, EdgeLabels, class_ratio_per_step
from rex.annotate.make import ANNOTATORS, check_annotator_name, make_annotator
from rex.problems.compared import CLASS_NAMES, PCTSPTW_COMPARED, comparison

__all__ = [
    "ANNOTATORS",
    "CLASS_NAMES",
    "KEPT_RULES",
    "PCTSPTW_COMPARED",
    "STRATEGIES",
    "AnnotationError",
    "Annotator",
    "EdgeLabels",
    "ExactAnnotator",
    "HeuristicAnnotator",
    "annotate",
    "annotate_visited",
    "check_annotator_name",
    "check_kept_rule",
    "class_ratio_per_step",
    "comparison",
    "kept_nodes",
    "make_annotator",
]
