"""Concorde adapter, used only when the optional ``pyconcorde`` package is importable.

Concorde is not on the package registries (install pyconcorde from its
repository; ``pip install rex[concorde]`` documents the extra). Concorde
solves symmetric TSPs without side constraints, so a prefix ``0 -> ... -> c``
is contracted: the interior prefix nodes are removed, the edge depot–c gets
cost 0 and every other edge cost ``+M`` (with ``M`` above any tour cost).
Every tour has the same number of edges, so the optimum is the cheapest tour
that uses depot–c, i.e. the cheapest completion of the prefix.
"""

from __future__ import annotations

import os
import tempfile
from typing import ClassVar

import numpy as np

from rex.errors import SolveError, UnsupportedError
from rex.problems.base import RoutingInstance
from rex.problems.scaling import IntegerData
from rex.solvers.base import RawResult, Solver, free_nodes

# Concorde's integer edge weights are 32-bit: keep n * (max cost + M) below 2**31.
_CONCORDE_MAX_TOTAL = 2**31 - 1


def concorde_available() -> bool:
    """True when the pyconcorde package can be imported."""
    try:
        import concorde.tsp  # noqa: F401
    except ImportError:
        return False
    return True


class ConcordeSolver(Solver):
    """Concorde exact TSP (symmetric distances), when pyconcorde is installed.

    Parameters
    ----------
    scale : int
        Integer scaling of distances; lowered automatically (never raised) so
        Concorde's 32-bit weights cannot overflow.

    Raises
    ------
    UnsupportedError
        On construction when pyconcorde is not importable, naming the extra.
    """

    name: ClassVar[str] = "concorde"
    problems: ClassVar[frozenset[str]] = frozenset({"tsp"})

    def __init__(self, scale: int = 100_000) -> None:
        if not concorde_available():
            raise UnsupportedError(
                "the concorde solver needs the optional pyconcorde package, which is not installed; "
                "install it from https://github.com/jvkersch/pyconcorde (extra: rex[concorde]) "
                "or use the 'exact' solver, which proves the same optima"
            )
        self.weight_scale = scale

    def supports(self, instance: RoutingInstance) -> bool:
        """Symmetric TSPs only."""
        return super().supports(instance) and instance.symmetric

    def _solve(self, instance: RoutingInstance, prefix: tuple[int, ...]) -> RawResult:
        from concorde.tsp import TSPSolver

        current = prefix[-1]
        nodes = np.array([0, *([current] if current != 0 else []), *free_nodes(instance, prefix)])
        n = nodes.size
        scale = self.weight_scale
        largest = float(instance.distances.max())
        # n edges of at most (largest * scale + M) with M = n * largest * scale + 1
        while scale > 1 and n * (2 * n + 1) * largest * scale >= _CONCORDE_MAX_TOTAL:
            scale //= 10
        cost = IntegerData(instance, scale).cost[np.ix_(nodes, nodes)]
        if current != 0:
            big = int(n * cost.max() + 1)
            cost = cost + big
            np.fill_diagonal(cost, 0)
            cost[0, 1] = cost[1, 0] = 0
        with tempfile.TemporaryDirectory(prefix="rex-concorde-") as directory:
            path = os.path.join(directory, "problem.tsp")
            rows = "\n".join(" ".join(map(str, row)) for row in cost.tolist())
            with open(path, "w") as f:
                f.write(
                    f"NAME: rex\nTYPE: TSP\nDIMENSION: {n}\nEDGE_WEIGHT_TYPE: EXPLICIT\n"
                    f"EDGE_WEIGHT_FORMAT: FULL_MATRIX\nEDGE_WEIGHT_SECTION\n{rows}\nEOF\n"
                )
            # Concorde writes its work files into the current directory: keep them in ours
            previous = os.getcwd()
            os.chdir(directory)
            try:
                result = TSPSolver.from_tspfile(path).solve(verbose=False)
            finally:
                os.chdir(previous)
        if not getattr(result, "found_tour", True):
            raise SolveError(f"Concorde found no tour for prefix {list(prefix)}")
        cycle = [int(nodes[i]) for i in result.tour]
        start = cycle.index(0)
        cycle = cycle[start:] + cycle[:start]
        if current != 0 and cycle[1] != current:
            cycle = [0, *cycle[1:][::-1]]
        route = (*prefix, *[v for v in cycle[1:] if v not in prefix], 0)
        data = IntegerData(instance)
        return RawResult([route], scaled_objective=data.route_cost(route), proven_optimal=True)
