"""Command-line arguments and their reading, shared by ``rex`` and ``rex explain``.

Kept apart from both commands so neither imports the other.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rex.errors import RexError, SolveError
from rex.problems import PROBLEMS, generate, parse_route_text, split_flat_route
from rex.problems.base import RoutingInstance, route_ids
from rex.problems.io import load_instance
from rex.solvers import CAPABILITIES, SOLVERS, make_solver

#: who makes the route when neither --route, --solution nor --solver is given, and who next
DEFAULT_ROUTE_SOLVER, FALLBACK_ROUTE_SOLVER = "ortools", "pyvrp"


def instance_args(parser: argparse.ArgumentParser) -> None:
    """--problem, --customers, --seed, --instance."""
    parser.add_argument("--problem", choices=sorted(PROBLEMS), help="problem to generate")
    parser.add_argument("--customers", type=int, default=20, help="customers N (depot extra)")
    parser.add_argument("--seed", type=int, default=0, help="instance seed")
    parser.add_argument(
        "--instance", help="read the instance from a .json/.npz, VRPLIB .vrp or TSPLIB .tsp file"
    )


def route_args(parser: argparse.ArgumentParser) -> None:
    """--route, --solution and the solver that makes the route otherwise."""
    parser.add_argument(
        "--route", help="flat route, e.g. 0,4,2,0,5,1,0 (default: solve the instance)"
    )
    parser.add_argument(
        "--solution",
        help='JSON file ({"routes": [[0, ...], ...]} or a flat list) or a VRPLIB .sol file',
    )
    parser.add_argument(
        "--solver",
        choices=sorted(SOLVERS),
        help=f"route solver (default: {DEFAULT_ROUTE_SOLVER}, then {FALLBACK_ROUTE_SOLVER} where it "
        "finds no feasible route)",
    )


def routes_from_args(args, instance: RoutingInstance):
    """The routes to work on: --route, --solution, or the solver's solution of the instance."""
    if args.route and args.solution:
        raise RexError("give --route or --solution, not both")
    if args.solution and Path(args.solution).suffix.lower() == ".sol":
        from rex.problems.standard_files import read_solution

        return read_solution(args.solution, instance)
    if args.solution:
        try:
            data = json.loads(Path(args.solution).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise RexError(f"cannot read solution file {args.solution!r}: {exc}") from None
        data = data.get("routes", data) if isinstance(data, dict) else data
        if isinstance(data, list) and data and not any(isinstance(v, list) for v in data):
            flat = route_ids(data)  # a flat route: 0, 4, 2, 0, 5, 1, 0
            return split_flat_route(flat) if instance.multi_vehicle else (flat,)
        return instance.check_routes(data)
    if args.route:
        flat = parse_route_text(args.route)
        return split_flat_route(flat) if instance.multi_vehicle else (flat,)
    if args.solver is not None:
        return _solve(args.solver, instance)
    try:
        return _solve(DEFAULT_ROUTE_SOLVER, instance)
    except SolveError as exc:
        # OR-Tools' 100 solutions can miss tight windows (generated TSPTW-50, seed 1);
        # PyVRP, which makes the datasets' routes, finds them
        if instance.problem not in CAPABILITIES[FALLBACK_ROUTE_SOLVER]:
            raise
        print(
            f"rex: note: {exc}; solved with {FALLBACK_ROUTE_SOLVER} instead (--solver chooses)",
            file=sys.stderr,
        )
        return _solve(FALLBACK_ROUTE_SOLVER, instance)


def _solve(name: str, instance: RoutingInstance):
    """The routes solver ``name`` finds for ``instance`` (OR-Tools stopped after 100 solutions)."""
    options = {"time_limit": None, "solution_limit": 100} if name == "ortools" else {}
    return make_solver(name, **options).solve(instance).routes


def instance_from_args(args) -> RoutingInstance:
    """The instance the arguments name: --instance FILE, or --problem/--customers/--seed."""
    if args.instance:
        return load_instance(args.instance)
    if not args.problem:
        raise RexError("give --problem (with --customers and --seed) or --instance FILE")
    return generate(args.problem, args.customers, args.seed)
