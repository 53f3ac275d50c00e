"""The ``rex`` command line: ``solve``, ``annotate``, ``whynot``, ``explain``, ``evaluate``, ``generate``, ``solvers``.

Bad input ends with exit status 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from importlib.metadata import entry_points

from rex.annotate import (
    ANNOTATORS,
    KEPT_RULES,
    STRATEGIES,
    annotate,
    annotate_visited,
    make_annotator,
)
from rex.cli_args import instance_args, instance_from_args, route_args, routes_from_args
from rex.counterfactual import WhyNotQuestion, counterfactual
from rex.errors import RexError
from rex.problems import parse_route_text, split_flat_route
from rex.problems.base import RoutingInstance
from rex.problems.compared import CLASS_NAMES, PCTSPTW_COMPARED
from rex.problems.io import save_instance
from rex.solvers import CAPABILITIES, SOLVERS, make_solver
from rex.stopping import Stopped, say_stop, signal_behind, sigterm_raises

# CLI flag -> (solver names it applies to, option name)
SOLVER_FLAGS = {
    "time_limit": ({"ortools", "exact"}, "time_limit"),
    "solution_limit": ({"ortools"}, "solution_limit"),
    "first_solution": ({"ortools"}, "first_solution_strategy"),
    "metaheuristic": ({"ortools"}, "metaheuristic"),
    "prefix_mode": ({"ortools"}, "prefix_mode"),
    "max_trials": ({"lkh"}, "max_trials"),
    "runs": ({"lkh"}, "runs"),
}


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line with exit status 2."""

    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _annotate(args) -> dict:
    instance = instance_from_args(args)
    routes = routes_from_args(args, instance)
    annotator = make_annotator(
        args.annotator,
        args.strategy,
        kept_rule=args.kept_rule,
        pctsptw_compared=args.pctsptw_compared,
    )
    labels = annotate(instance, routes, annotator)
    report = describe(instance, routes, {"seed": None if args.instance else args.seed})
    report.pop("states")
    report.update(
        annotator=labels.annotator,
        strategy=labels.strategy,
        kept_rule=args.kept_rule,
        pctsptw_compared=args.pctsptw_compared,
        class_names=list(labels.class_names),
        labels=[list(x) for x in labels.labels],
        label_names=labels.named(),
        solves=labels.solves,
        seconds=labels.seconds,
    )
    return report


def _whynot(args) -> dict:
    instance = instance_from_args(args)
    routes = routes_from_args(args, instance)
    question = WhyNotQuestion(args.vehicle, args.step, args.node)
    cf = counterfactual(instance, routes, question)
    annotator = make_annotator(args.annotator)
    actual_labels = annotate(instance, routes, annotator).labels
    cf_labels = annotate_visited(instance, cf.routes, annotator).labels
    actual_eval = instance.evaluate(routes)
    return {
        "problem": instance.problem,
        "question": {
            "vehicle": args.vehicle,
            "step": args.step,
            "actual_edge": list(cf.actual_edge),
            "counterfactual_edge": list(cf.counterfactual_edge),
        },
        "class_names": list(CLASS_NAMES[instance.problem]),
        "actual": {
            "routes": [list(r) for r in routes],
            "objective": actual_eval.objective,
            "labels": [list(x) for x in actual_labels],
        },
        "counterfactual": {
            "routes": [list(r) for r in cf.routes],
            "objective": cf.evaluation.objective,
            "feasible": cf.evaluation.feasible,
            "skipped": list(cf.skipped),
            "feasibility_ratio": cf.feasibility_ratio,
            "solver": cf.solver,
            "labels": None if cf_labels is None else [list(x) for x in cf_labels],
        },
    }


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``rex`` command."""
    parser = _Parser(
        prog="rex",
        description="Explain vehicle routes.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="""examples:
  rex explain --demo kyoto "Why Ginkaku-ji after Fushimi Inari instead of Kiyomizu-dera?"
  rex solve --problem tsptw --customers 20 --seed 1
  rex annotate --problem cvrp --customers 20 --seed 1 --solver ortools
  rex app                                   # the Kyoto tour app on http://127.0.0.1:8501/
  rex data verify data/tsptw20/train        # with the pipeline extra
""",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    solve = sub.add_parser("solve", help="solve an instance, optionally after a fixed prefix")
    instance_args(solve)
    solve.add_argument("--solver", default="ortools", choices=sorted(SOLVERS))
    solve.add_argument("--prefix", default="0", help="fixed route start, e.g. 0,5,3")
    solve.add_argument("--time-limit", type=float, help="seconds (ortools, exact)")
    solve.add_argument("--solution-limit", type=int, help="improving solutions (ortools)")
    solve.add_argument("--first-solution", help="OR-Tools first solution strategy")
    solve.add_argument("--metaheuristic", help="OR-Tools local search metaheuristic")
    solve.add_argument("--prefix-mode", choices=("locks", "residual"), help="ortools prefix mode")
    solve.add_argument("--max-trials", type=int, help="LKH MAX_TRIALS")
    solve.add_argument("--runs", type=int, help="LKH RUNS")

    evaluate = sub.add_parser("evaluate", help="evaluate a given route")
    instance_args(evaluate)
    evaluate.add_argument("--route", required=True, help="flat route, e.g. 0,4,2,0,5,1,0 for CVRP")

    annotate = sub.add_parser("annotate", help="label every edge of a route with its intention")
    instance_args(annotate)
    route_args(annotate)
    annotate.add_argument("--annotator", default="exact", choices=ANNOTATORS)
    annotate.add_argument("--strategy", default="fast", choices=STRATEGIES)
    annotate.add_argument(
        "--kept-rule",
        default="unserved",
        choices=KEPT_RULES,
        help="CVRP compared TSP: without the customers earlier vehicles served (rex's), or "
        "with every customer that fits the load (the reference code's)",
    )
    annotate.add_argument(
        "--pctsptw-compared",
        default="tsptw",
        choices=PCTSPTW_COMPARED,
        help="PCTSPTW's compared problem after the TSP: the TSPTW (the paper's text) or the "
        "PCTSP over the reachable nodes (the reference code's)",
    )

    whynot = sub.add_parser("whynot", help="counterfactual route of a why-not question")
    instance_args(whynot)
    route_args(whynot)
    whynot.add_argument("--vehicle", type=int, default=0, help="vehicle index (CVRP)")
    whynot.add_argument("--step", type=int, required=True, help="1-based step of the actual edge")
    whynot.add_argument("--node", type=int, required=True, help="the alternative next node")
    whynot.add_argument("--annotator", default="exact", choices=ANNOTATORS)

    gen = sub.add_parser("generate", help="write a generated instance to a file")
    instance_args(gen)
    gen.add_argument("--out", required=True, help="output file (.json or .npz)")

    sub.add_parser("solvers", help="print which solver serves which problem")
    from rex.explain.cli import register as register_explain

    register_explain(sub)
    # commands of installed extensions (the pipeline's `rex data ...`): the library
    # must not import them, so they register themselves through an entry point
    for entry in entry_points(group="rex.commands"):
        entry.load()(sub)
    return parser


def _solver_options(args) -> dict:
    options = {}
    for flag, (solvers, option) in SOLVER_FLAGS.items():
        value = getattr(args, flag)
        if value is None:
            continue
        if args.solver not in solvers:
            raise RexError(f"--{flag.replace('_', '-')} does not apply to solver {args.solver!r}")
        options[option] = value
    if args.solver == "ortools" and args.solution_limit is not None and args.time_limit is None:
        options["time_limit"] = None  # a solution limit alone makes the run deterministic
    return options


def describe(instance: RoutingInstance, routes, extra: dict | None = None) -> dict:
    """JSON-ready report of a solution: routes, objective, feasibility, per-step states."""
    evaluation = instance.evaluate(routes)
    report = {
        "problem": instance.problem,
        "customers": instance.customers,
        **(extra or {}),
        "routes": [list(s.route) for s in evaluation.states],
        "objective": evaluation.objective,
        "length": evaluation.length,
        "feasible": evaluation.feasible,
        "violation": evaluation.violation.message if evaluation.violation else None,
        "unvisited": list(evaluation.unvisited),
        **evaluation.extras,
        "states": [[s.at(i) for i in range(len(s.route))] for s in evaluation.states],
    }
    return report


def _solve(args) -> dict:
    instance = instance_from_args(args)
    solver = make_solver(args.solver, **_solver_options(args))
    prefix = parse_route_text(args.prefix)
    solution = solver.solve(instance, prefix)
    extra = {
        "seed": None if args.instance else args.seed,
        "solver": solution.solver,
        "prefix": list(prefix),
    }
    report = describe(instance, solution.routes, extra)
    report.update(
        seconds=solution.seconds,
        scaled_objective=solution.scaled_objective,
        proven_optimal=solution.proven_optimal,
    )
    return report


def _evaluate(args) -> dict:
    instance = instance_from_args(args)
    flat = parse_route_text(args.route)
    routes = split_flat_route(flat) if instance.multi_vehicle else [flat]
    return describe(instance, routes, {"seed": None if args.instance else args.seed})


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    """Parsed arguments; a word left over is refused by the sub-command it belongs to, with
    its usage line and, for a question in words, the hint to quote it."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        command = sub.choices[args.command]
        hint = ""
        if getattr(args, "question", None) and not any(w.startswith("-") for w in extra):
            hint = f' (put the question in quotes: "{args.question} {" ".join(extra)}")'
        command.print_usage(sys.stderr)
        command.error(f"unrecognized arguments: {' '.join(extra)}{hint}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rex`` console script."""
    args = _parse(argv)
    try:
        with sigterm_raises():
            return _run(args)
    except (Stopped, KeyboardInterrupt, Exception) as exc:
        # a signal that lands inside the standard library (a thread starting, a lock being
        # released) comes back as that code's own error with the stop behind it
        if (code := say_stop(f"rex {args.command}", exc)) is None:
            raise
        return code


def _run(args) -> int:
    """Run the parsed command; its exit status."""
    try:
        if getattr(args, "handler", None) is not None:
            report = args.handler(args)
        elif args.command == "solve":
            report = _solve(args)
        elif args.command == "evaluate":
            report = _evaluate(args)
        elif args.command == "annotate":
            report = _annotate(args)
        elif args.command == "whynot":
            report = _whynot(args)
        elif args.command == "generate":
            path = save_instance(instance_from_args(args), args.out)
            report = {"written": str(path)}
        else:
            report = {name: sorted(problems) for name, problems in CAPABILITIES.items()}
    except (RexError, ValueError, OSError) as exc:
        if signal_behind(exc) is not None:
            raise  # the stop (SIGTERM or Ctrl-C), said by main()
        print(f"rex: error: {exc}", file=sys.stderr)
        return 2
    if report is None:  # the command printed its own (text) output
        return 0
    try:
        sys.stdout.write(json.dumps(report) + "\n")
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. piped into `head`: not an error of ours
        sys.stderr.close()
    except OSError as exc:  # stdout on a full disk (or /dev/full)
        print(f"rex: error: cannot write the answer: {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
