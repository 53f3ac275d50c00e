"""Command-line arguments and their reading, shared by ``rex`` and ``rex explain``.

Kept apart from both commands so neither imports the other.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rex.errors import RexError
from rex.problems import PROBLEMS, generate, parse_route_text, split_flat_route
from rex.problems.base import RoutingInstance, route_ids
from rex.problems.io import load_instance
from rex.solvers import SOLVERS, make_solver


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
    parser.add_argument("--solver", default="ortools", choices=sorted(SOLVERS), help="route solver")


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
    options = {"time_limit": None, "solution_limit": 100} if args.solver == "ortools" else {}
    return make_solver(args.solver, **options).solve(instance).routes


def instance_from_args(args) -> RoutingInstance:
    """The instance the arguments name: --instance FILE, or --problem/--customers/--seed."""
    if args.instance:
        return load_instance(args.instance)
    if not args.problem:
        raise RexError("give --problem (with --customers and --seed) or --instance FILE")
    return generate(args.problem, args.customers, args.seed)
