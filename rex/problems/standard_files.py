"""Standard instance files: VRPLIB (CVRP instances and solutions) and TSPLIB (TSP).

Files are read with the ``vrplib`` package and mean what the formats say:

- distances are the file's: ``EUC_2D`` rounded to the nearest integer
  (TSPLIB's ``nint``), ``CEIL_2D`` rounded up, ``EXPLICIT`` matrices as given;
  they become the instance's ``travel_time`` (the coordinates are kept for
  pictures), so a known optimum of a file is the optimum rex finds;
- the depot (``DEPOT_SECTION``, VRPLIB's node 1 by default) becomes node 0,
  the other nodes keep their order;
- a VRPLIB solution lists each route's customers (``Route #1: 3 1 2``),
  customer ``k`` being the file's node ``k + 1``: the depot is implicit.

Writing keeps rex's own distances exactly: an instance with a matrix is
written as an ``EXPLICIT FULL_MATRIX`` of its integer costs
(:class:`~rex.problems.scaling.IntegerData`, distances x ``scale``), with the
coordinates as ``NODE_COORD_SECTION`` for display; reading such a file back
gives the same optimal routes (objectives ``scale`` times larger).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from rex.atomic import write_atomic
from rex.errors import InstanceError, RouteError
from rex.problems.base import RoutingInstance
from rex.problems.cvrp import CVRPInstance
from rex.problems.scaling import IntegerData
from rex.problems.tsp import TSPInstance

STANDARD_SUFFIXES = (".vrp", ".tsp")
SOLUTION_SUFFIX = ".sol"


def _distances(data: dict, path: Path) -> np.ndarray:
    """The file's distance matrix by its EDGE_WEIGHT_TYPE."""
    kind = str(data.get("edge_weight_type", "EXPLICIT")).upper()
    if "edge_weight" not in data:
        raise InstanceError(f"{path}: no distances (EDGE_WEIGHT_SECTION or coordinates) found")
    weights = np.asarray(data["edge_weight"], dtype=np.float64)
    if kind == "EUC_2D":
        return np.floor(weights + 0.5)  # TSPLIB's nint
    if kind == "CEIL_2D":
        return np.ceil(weights - 1e-9)
    if kind in ("EXPLICIT", "EXACT_2D", "FLOAT_2D"):
        return weights
    raise InstanceError(
        f"{path}: EDGE_WEIGHT_TYPE {kind} is not supported; expected EUC_2D, CEIL_2D or EXPLICIT"
    )


def _whole_numbers(data: dict, key: str, section: str, path: Path, count: int | None):
    """The file's ``section`` as whole numbers (``count`` of them; one when None), or an
    :class:`InstanceError` naming the section and the value that is missing or not whole."""
    if key not in data:
        raise InstanceError(f"{path}: no {section}; a CVRP file needs one")
    values = np.atleast_1d(np.asarray(data[key], dtype=np.float64))
    if count is not None and values.size != count:
        raise InstanceError(f"{path}: {section} has {values.size} values for {count} nodes")
    bad = values[(values != np.round(values)) | ~np.isfinite(values)]
    if bad.size:
        raise InstanceError(f"{path}: {section} value {bad[0]:g} is not a whole number")
    huge = values[np.abs(values) >= 2.0**63]  # would wrap around in int64, silently
    if huge.size:
        raise InstanceError(f"{path}: {section} value {huge[0]:g} does not fit a 64-bit integer")
    return values.astype(np.int64) if count is not None else values[0]


def _depot_first(nodes: int, depot: int) -> np.ndarray:
    return np.array([depot, *[i for i in range(nodes) if i != depot]], dtype=np.int64)


def read_standard(path: str | os.PathLike) -> RoutingInstance:
    """A CVRP instance from a VRPLIB ``.vrp`` file or a TSP from a TSPLIB ``.tsp`` file.

    Raises
    ------
    InstanceError
        For a missing or malformed file, or a type rex does not read (naming it).
    """
    import vrplib

    path = Path(path)
    if not path.is_file():
        raise InstanceError(f"instance file {str(path)!r} does not exist")
    try:
        data = vrplib.read_instance(str(path))
    except Exception as exc:
        raise InstanceError(f"cannot read {str(path)!r} as VRPLIB/TSPLIB: {exc}") from None
    try:
        return _instance_of(data, path)
    except (TypeError, ValueError, IndexError, KeyError) as exc:
        if isinstance(exc, InstanceError):
            raise
        # the sections checked below are named; this is the net for the ones vrplib parses
        raise InstanceError(f"{path}: malformed section ({type(exc).__name__}: {exc})") from None


def _instance_of(data: dict, path: Path) -> RoutingInstance:
    """The instance of ``data`` (a parsed VRPLIB/TSPLIB file), each section checked."""
    kind = str(data.get("type", "")).upper().split()[0] if data.get("type") else ""
    matrix = _distances(data, path)
    nodes = matrix.shape[0]
    dimension = data.get("dimension")
    try:
        # an infinite DIMENSION (1e309) or a word is no count either
        matches = dimension is None or int(dimension) == nodes
    except (OverflowError, ValueError, TypeError):
        matches = False
    if not matches:
        raise InstanceError(f"{path}: DIMENSION {dimension}, but the file describes {nodes} nodes")
    coords = data.get("node_coord")
    if coords is not None:
        try:
            coords = np.asarray(coords, dtype=np.float64)
        except ValueError:
            raise InstanceError(
                f"{path}: NODE_COORD_SECTION rows must each hold a node id and two coordinates"
            ) from None
        if coords.shape != (nodes, 2):
            raise InstanceError(
                f"{path}: NODE_COORD_SECTION gives {len(coords)} nodes of "
                f"{coords.shape[1] if coords.ndim == 2 else 0} coordinates; expected {nodes} of 2"
            )
    if kind == "CVRP":
        depots = np.atleast_1d(data.get("depot", [0]))
        if depots.size != 1:
            raise InstanceError(f"{path}: {depots.size} depots; rex's CVRP has one")
        first = float(depots[0])  # the reader's 0-based id; inf or 2.5 from a damaged file
        if not (np.isfinite(first) and first.is_integer()):
            raise InstanceError(f"{path}: DEPOT_SECTION names {first + 1:g}; expected a node id")
        depot = int(first)
        if not 0 <= depot < nodes:
            raise InstanceError(
                f"{path}: DEPOT_SECTION names node {depot + 1}, but the file has {nodes} nodes"
            )
        order = _depot_first(nodes, depot)
        return CVRPInstance(
            coords=None if coords is None else coords[order],
            travel_time=matrix[np.ix_(order, order)],
            demands=_whole_numbers(data, "demand", "DEMAND_SECTION", path, nodes)[order],
            capacity=int(_whole_numbers(data, "capacity", "CAPACITY", path, None)),
        )
    if kind in ("TSP", "ATSP"):
        return TSPInstance(coords=coords, travel_time=matrix)
    raise InstanceError(f"{path}: TYPE {kind or '(none)'} is not read; rex reads CVRP, TSP, ATSP")


def write_standard(instance: RoutingInstance, path: str | os.PathLike, scale: int = 1) -> Path:
    """Write a TSP (``.tsp``) or CVRP (``.vrp``) instance, atomically (module docstring).

    ``scale`` multiplies distances before rounding to the integers the formats hold.
    """

    path = Path(path)
    expected = {"tsp": ".tsp", "cvrp": ".vrp"}.get(instance.problem)
    if expected is None:
        raise InstanceError(
            f"{instance.problem} has no standard file format here (TSP and CVRP do)"
        )
    if path.suffix != expected:
        raise InstanceError(f"a {instance.problem} file must end in {expected}, got {path.name!r}")
    cost = IntegerData(instance, scale).cost
    n = instance.num_nodes
    lines = [
        f"NAME : {path.stem}",
        f"TYPE : {'CVRP' if instance.problem == 'cvrp' else ('TSP' if instance.symmetric else 'ATSP')}",
        f"DIMENSION : {n}",
        "EDGE_WEIGHT_TYPE : EXPLICIT",
        "EDGE_WEIGHT_FORMAT : FULL_MATRIX",
    ]
    if instance.problem == "cvrp":
        lines.append(f"CAPACITY : {int(instance.capacity)}")
    if instance.coords is not None:
        lines.append("NODE_COORD_SECTION")
        lines += [f"{i + 1} {x!r} {y!r}" for i, (x, y) in enumerate(instance.coords.tolist())]
    lines.append("EDGE_WEIGHT_SECTION")
    lines += [" ".join(map(str, row)) for row in cost.tolist()]
    if instance.problem == "cvrp":
        lines.append("DEMAND_SECTION")
        lines += [f"{i + 1} {int(q)}" for i, q in enumerate(instance.demands)]
        lines += ["DEPOT_SECTION", "1", "-1"]
    lines.append("EOF")
    return write_atomic(path, "\n".join(lines) + "\n")


def read_solution(
    path: str | os.PathLike, instance: RoutingInstance
) -> tuple[tuple[int, ...], ...]:
    """The routes of a VRPLIB ``.sol`` file (``Route #k: ...`` lines), depot added, validated."""
    import vrplib

    path = Path(path)
    if not path.is_file():
        raise RouteError(f"solution file {str(path)!r} does not exist")
    try:
        routes = vrplib.read_solution(str(path))["routes"]
    except Exception as exc:
        raise RouteError(f"cannot read {str(path)!r} as a VRPLIB solution: {exc}") from None
    if not routes:
        raise RouteError(f"{path}: no 'Route #k:' lines")
    return instance.check_routes([(0, *map(int, route), 0) for route in routes])


def write_solution(routes, path: str | os.PathLike, cost: float | None = None) -> Path:
    """Write routes as a VRPLIB ``.sol`` file (customers only, ``Cost`` when given), atomically."""
    path = Path(path)
    lines = [
        f"Route #{k + 1}: " + " ".join(str(v) for v in route if v != 0)
        for k, route in enumerate(routes)
    ]
    if cost is not None:
        lines.append(f"Cost {cost:g}")
    return write_atomic(path, "\n".join(lines) + "\n")
