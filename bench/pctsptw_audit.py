"""Why PCTSPTW-50's label audit fails, and what an exact reference would cost.

Above 12 free customers the exact annotator solves PCTSPTW's compared TSPTW with PyVRP
(200 iterations), so its audit compares two heuristic answers. On the same routes this
prints the edge agreement of the dataset's labels (LKH on the contracted residual, as
``configs/data/pctsptw50.yaml``) with the audit's reference and with a reference at 10x
the iterations, and of the two references with each other, with the CPU seconds of each
labelling (the audit's reference is the baseline). Then, step by step along the first
routes, whether CP-SAT (``ExactTSPTWSolver``) proves the compared TSPTW optimal within
``--cpsat-seconds``: what an exact TSPTW reference for large residuals would cost.
Last, two candidate exact methods for large residuals, measured on the same steps: how
wide the windows are against the arrival times they constrain (what a dynamic program
that prunes by the windows could prune), and CP-SAT on the TSP without time variables with
the windows enforced lazily (each violated path is cut off and the TSP solved again).
And for the reference code's rule (PCTSP compared, whose audit is exact), the labels'
agreement with it under stronger PCTSP settings (more iterations, restarts from several
seeds), with each setting's gap to the exact PCTSP, and that gap per PyVRP seed; CP-SAT
started from PyVRP's answer (``warm``); whether restarts buy the routes' gap too
(``routes``); and how many free customers each step's compared TSPTW has on the dataset's
own routes, so how much of rex's-rule audit is exact (``residuals``), and how often the
audit's PyVRP fallback mislabels an edge where CP-SAT still proves the answer (``fallback``).

Usage: ``python bench/pctsptw_audit.py [--instances 6] [--customers 50] [--cpsat-routes 2]
[--cpsat-seconds 10] [--lazy-seconds 30] [--fallback-customers 20] [--only PART]
[--pctsp-settings KEY ...]``
"""

from __future__ import annotations

import argparse
import functools
import itertools
import time

import numpy as np

from rex.annotate import AnnotationError, ExactAnnotator, annotate, kept_nodes, make_annotator
from rex.errors import SolveError
from rex.problems import generate
from rex.problems.compared import compared_instance
from rex.problems.scaling import IntegerData
from rex.solvers import PyVrpSolver
from rex.solvers.base import free_nodes
from rex.solvers.exact import circuit_arcs, circuit_order, solve_circuit
from rex.solvers.exact_tsptw import ExactTSPTWSolver

SEED = 10_000  # instances drawn apart from every dataset's seeds


@functools.cache
def dataset_route_options() -> dict:
    """The route solver options of ``configs/data/pctsptw50.yaml`` (read once)."""
    from pipeline.dataset.config import load_config

    return dict(load_config("configs/data/pctsptw50.yaml").route_solver.options)


def dataset_routes(customers: int, index: int):
    """Instance ``SEED + index`` and its routes by the dataset's own route solver."""
    instance = generate("pctsptw", customers, SEED + index)
    return instance, PyVrpSolver(**dataset_route_options()).solve(instance).routes


def flat_labels(instance, routes, annotator) -> np.ndarray:
    """Every edge's label of ``routes``, the vehicles' sequences joined."""
    return np.concatenate([np.asarray(r) for r in annotate(instance, routes, annotator).labels])


def agreement(args) -> None:
    """Edge agreement of the labels with both references, and their CPU seconds."""
    annotators = {
        "labels (lkh)": make_annotator("lkh", contract_prefix=True),
        "audit reference (PyVRP 200 above 12 free)": ExactAnnotator(),
        "10x reference (PyVRP 2000 above 12 free)": ExactAnnotator(
            ortools=PyVrpSolver(iterations=2000)
        ),
        # restarts (PyVrpOptions.restarts): the best of several searches from other seeds
        "labels, TSPTW by PyVRP 10 x 20 restarts": make_annotator(
            "lkh", contract_prefix=True, tsptw_solver={"iterations": 20, "restarts": 10}
        ),
        "restart reference (PyVRP 10 x 200 above 12 free)": ExactAnnotator(
            ortools=PyVrpSolver(iterations=200, restarts=10)
        ),
    }
    labels = {name: [] for name in annotators}
    cpu = dict.fromkeys(annotators, 0.0)
    for index in range(args.instances):
        instance = generate("pctsptw", args.customers, SEED + index)
        routes = PyVrpSolver(iterations=500).solve(instance).routes
        for name, annotator in annotators.items():
            started = time.process_time()
            labels[name].append(flat_labels(instance, routes, annotator))
            cpu[name] += time.process_time() - started
    flat = {name: np.concatenate(parts) for name, parts in labels.items()}
    names = list(annotators)
    print(f"{args.instances} PCTSPTW-{args.customers} routes, {flat[names[0]].size} edges")
    for a, b in itertools.combinations(range(len(names)), 2):
        share = np.mean(flat[names[a]] == flat[names[b]])
        print(f"  {names[a]} ~ {names[b]}: {100 * share:.2f} % of edges agree")
    base = cpu[names[1]]
    for name in names:
        print(f"  {name}: {cpu[name]:.1f} CPU-s ({cpu[name] / base:.2f}x the audit reference)")


def probed_steps(args):
    """Every 5th step of the first ``--cpsat-routes`` routes: (route index, step, compared
    TSPTW instance, its local prefix, free customers)."""
    for index in range(args.cpsat_routes):
        instance = generate("pctsptw", args.customers, SEED + index)
        routes = PyVrpSolver(iterations=500).solve(instance).routes
        route = routes[0]
        for step in range(1, len(route) - 1, 5):
            kept = kept_nodes(instance, routes, 0, step)
            local = {int(node): i for i, node in enumerate(kept)}
            prefix = tuple(local[v] for v in route[:step])
            sub = compared_instance(instance, kept, "tsptw")
            yield index, step, sub, prefix, len(kept) - len(set(prefix))


def cpsat_proofs(args) -> None:
    """Whether CP-SAT proves each step's compared TSPTW optimal within the limit."""
    exact = ExactTSPTWSolver(max_free=args.customers, time_limit=args.cpsat_seconds)
    print(f"CP-SAT on the compared TSPTW, {args.cpsat_seconds:g} s per step:")
    for index, step, sub, prefix, free in probed_steps(args):
        started = time.process_time()
        try:
            proven = exact.solve(sub, prefix)
            verdict = "proven optimal" if proven.proven_optimal else "not proven"
        except SolveError:
            verdict = "not proven"
        print(f"  route {index} step {step:2d}: {free:2d} free customers, {verdict} "
              f"({time.process_time() - started:.1f} CPU-s)")  # fmt: skip


def window_width(args) -> None:
    """Mean window width against the spread of the window opens (the DP's pruning room)."""
    widths, spreads = [], []
    for index in range(args.instances):
        windows = generate("pctsptw", args.customers, SEED + index).windows[1:]
        widths.append(np.mean(windows[:, 1] - windows[:, 0]))
        spreads.append(np.ptp(windows[:, 0]))
    print(
        f"windows: mean width {np.mean(widths):.1f}, opens spread over {np.mean(spreads):.1f} "
        f"(width / spread {np.mean(widths) / np.mean(spreads):.2f}; {args.instances} instances)"
    )


def _first_violation(order, start_time, data) -> int | None:
    """Position of the first node of ``order`` served after its window closes, or None."""
    low, high = data.windows[:, 0], data.windows[:, 1]
    time_now = start_time
    for k in range(1, len(order)):
        time_now += data.travel[order[k - 1], order[k]]
        if order[k] != 0:
            time_now = max(time_now, low[order[k]])
        if time_now > high[order[k]]:
            return k
    return None


def lazy_tsptw(instance, prefix, seconds: float):
    """CP-SAT's TSP with the windows enforced by infeasible-path cuts: (verdict, cuts)."""
    from ortools.sat.python import cp_model

    data = IntegerData(instance)
    start = prefix[-1]
    start_time = data.time(float(instance.prefix_state(prefix).time[-1]))
    model = cp_model.CpModel()
    index, arcs, terms = circuit_arcs(model, data.cost, start, free_nodes(instance, prefix))
    literal = {(a, b): lit for _, lit, a, b in terms}
    if start != 0:
        fixed = model.NewBoolVar("prefix")
        model.Add(fixed == 1)
        arcs.append((index[0], index[start], fixed))
    model.AddCircuit(arcs)
    model.Minimize(sum(c * lit for c, lit, _, _ in terms))
    began, cuts = time.process_time(), 0
    while (left := seconds - (time.process_time() - began)) > 0:
        solver, status = solve_circuit(model, left)
        if status == cp_model.INFEASIBLE:
            return "proven infeasible", cuts
        if status != cp_model.OPTIMAL:
            break
        order = (start, *circuit_order(solver, terms, start), 0)
        bad = _first_violation(order, start_time, data)
        if bad is None:
            return "proven optimal", cuts
        # the shortest violated tail ending at ``bad``, started at its first node's open
        first = next(
            i
            for i in range(bad - 1, -1, -1)
            if i == 0
            or _first_violation(order[i : bad + 1], int(data.windows[order[i], 0]), data)
            is not None
        )
        path = [literal[order[k - 1], order[k]] for k in range(first + 1, bad + 1)]
        model.Add(sum(path) <= len(path) - 1)
        cuts += 1
    return "not proven", cuts


def lazy_proofs(args) -> None:
    """Whether the lazy-cut TSPTW proves each step's compared TSPTW within the limit."""
    print(f"CP-SAT TSP with lazy window cuts, {args.lazy_seconds:g} s per step:")
    for index, step, sub, prefix, free in probed_steps(args):
        started = time.process_time()
        verdict, cuts = lazy_tsptw(sub, prefix, args.lazy_seconds)
        print(f"  route {index} step {step:2d}: {free:2d} free customers, {verdict} after "
              f"{cuts} cuts ({time.process_time() - started:.1f} CPU-s)")  # fmt: skip


PCTSP_SETTINGS = {  # --pctsp-settings picks some by key
    "200": ("PyVRP 200 (shipped)", {"iterations": 200}),
    "1000": ("PyVRP 1000", {"iterations": 1000}),
    "2000": ("PyVRP 2000", {"iterations": 2000}),
    "1000-hinted": (
        "PyVRP 1000, 300 from the last route",
        {"iterations": 1000, "hinted_iterations": 300},
    ),
    # restarts: the best of several searches from consecutive seeds (PyVrpOptions.restarts)
    "5x200": ("PyVRP 5 x 200 (restarts)", {"iterations": 200, "restarts": 5}),
    "5x40": ("PyVRP 5 x 40 (restarts)", {"iterations": 40, "restarts": 5}),
    "10x20": ("PyVRP 10 x 20 (restarts)", {"iterations": 20, "restarts": 10}),
    "20x10": ("PyVRP 20 x 10 (restarts)", {"iterations": 10, "restarts": 20}),
    "20x20": ("PyVRP 20 x 20 (restarts)", {"iterations": 20, "restarts": 20}),
    "40x10": ("PyVRP 40 x 10 (restarts)", {"iterations": 10, "restarts": 40}),
    "80x5": ("PyVRP 80 x 5 (restarts)", {"iterations": 5, "restarts": 80}),
}


def step1_pctsp(args, index: int):
    """Instance ``index``'s routes, its step-1 compared PCTSP (reference rule) and that
    PCTSP's exact optimum."""
    from rex.solvers import ExactPCTSPSolver

    instance = generate("pctsptw", args.customers, SEED + index)
    routes = PyVrpSolver(iterations=500).solve(instance).routes
    sub = compared_instance(instance, kept_nodes(instance, routes, 0, 1), "pctsp")
    return instance, routes, sub, ExactPCTSPSolver().solve(sub, (0,)).scaled_objective


def _gap_pct(answer: int, optimum: int) -> float:
    return 100 * (answer - optimum) / optimum


def pctsp_settings(args) -> None:
    """The reference rule (PCTSP compared): label agreement with its exact audit per PCTSP
    setting of the labels, and each step-1 PCTSP answer's gap to the exact optimum."""
    settings = {PCTSP_SETTINGS[key][0]: PCTSP_SETTINGS[key][1] for key in args.pctsp_settings}
    agree = {name: [0, 0] for name in settings}
    cpu = dict.fromkeys(settings, 0.0)
    gaps = {name: [] for name in settings}
    for index in range(args.instances):
        instance, routes, sub, optimum = step1_pctsp(args, index)
        exact = annotate(instance, routes, ExactAnnotator(pctsptw_compared="pctsp")).labels[0]
        for name, options in settings.items():
            annotator = make_annotator(
                "lkh", contract_prefix=True, pctsptw_compared="pctsp", pctsp_solver=options
            )
            started = time.process_time()
            found = annotate(instance, routes, annotator).labels[0]
            cpu[name] += time.process_time() - started
            agree[name][0] += int(np.sum(np.asarray(found) == np.asarray(exact)))
            agree[name][1] += len(found)
            answer = PyVrpSolver(**options).solve(sub, (0,)).scaled_objective
            gaps[name].append(_gap_pct(answer, optimum))
    print(f"reference rule (PCTSP compared), {args.instances} PCTSPTW-{args.customers} routes:")
    for name, (same, total) in agree.items():
        print(f"  labels' PCTSP by {name}: {100 * same / total:.2f} % of {total} edges as the "
              f"exact audit, step-1 gap to the exact PCTSP {np.mean(gaps[name]):+.2f} % "
              f"(worst {max(gaps[name]):+.2f} %), {cpu[name]:.1f} CPU-s")  # fmt: skip


def pctsp_seeds(args) -> None:
    """The step-1 PCTSP gap of PyVRP (200 iterations) to the exact optimum per seed: whether
    restarts from other seeds are the lever that more iterations are not."""
    seeds = (1234, 1, 2, 3, 4)  # 1234 is the shipped seed
    print(f"step-1 PCTSP gap to the exact optimum, PyVRP 200 iterations, seeds {seeds}:")
    for index in range(args.instances):
        _, _, sub, optimum = step1_pctsp(args, index)
        gaps = [
            _gap_pct(
                PyVrpSolver(iterations=200, seed=seed).solve(sub, (0,)).scaled_objective, optimum
            )
            for seed in seeds
        ]
        print(f"  instance {index}: " + " ".join(f"{gap:+.2f} %" for gap in gaps)
              + f"; best of the {len(seeds)} {min(gaps):+.2f} %")  # fmt: skip


def warm_cp_sat(sub, start_route, seconds: float) -> int | None:
    """The best PCTSP tour CP-SAT (one worker) finds within ``seconds`` from ``start_route``
    as its hint (step 1: the whole tour free), scaled objective, None when it has none yet;
    not a proof."""
    from ortools.sat.python import cp_model

    from rex.solvers.exact import cp_sat_solver
    from rex.solvers.exact_pctsp import prize_circuit_model

    data = IntegerData(sub)
    free = free_nodes(sub, (0,))
    need = data.prize_still_needed((0,))
    model, terms, loops = prize_circuit_model(data.cost, 0, free, data.prizes, data.penalties, need)
    used = set(itertools.pairwise(start_route))
    for _, lit, a, b in terms:
        model.AddHint(lit, (a, b) in used)
    for v, lit in loops.items():  # the depot is on the route: it does not stay home
        model.AddHint(lit, v not in start_route)
    solver = cp_sat_solver(seconds)
    status = solver.Solve(model)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return None  # not even the hint's tour within the limit
    return round(solver.ObjectiveValue())


def warm_start(args) -> None:
    """The step-1 PCTSP gap to the exact optimum of PyVRP's best of 20 x 10 restarts, and of
    CP-SAT started from that answer for a fraction of a second: the next lever's size."""
    limits = (0.5, 5.0)
    gaps = {name: [] for name in ("PyVRP 20 x 10", *(f"+ CP-SAT {t:g} s" for t in limits))}
    cpu = dict.fromkeys(gaps, 0.0)
    for index in range(args.instances):
        _, _, sub, optimum = step1_pctsp(args, index)
        started = time.process_time()
        answer = PyVrpSolver(iterations=10, restarts=20).solve(sub, (0,))
        cpu["PyVRP 20 x 10"] += time.process_time() - started
        gaps["PyVRP 20 x 10"].append(_gap_pct(answer.scaled_objective, optimum))
        for seconds in limits:
            started = time.process_time()
            found = warm_cp_sat(sub, answer.route, seconds)
            value = (
                answer.scaled_objective if found is None else min(found, answer.scaled_objective)
            )
            cpu[f"+ CP-SAT {seconds:g} s"] += time.process_time() - started
            gaps[f"+ CP-SAT {seconds:g} s"].append(_gap_pct(value, optimum))
    print(f"step-1 PCTSP of {args.instances} PCTSPTW-{args.customers} routes (reference rule):")
    for name, values in gaps.items():
        exact = sum(gap < 1e-9 for gap in values)
        print(f"  {name}: mean gap {np.mean(values):+.2f} % (worst {max(values):+.2f} %), "
              f"{exact} of {len(values)} at the optimum, "
              f"{cpu[name] / args.instances:.2f} CPU-s per solve")  # fmt: skip


ROUTE_SETTINGS = {
    "PyVRP 500 (shipped)": {"iterations": 500},
    "PyVRP 5 x 100 (restarts)": {"iterations": 100, "restarts": 5},
    "PyVRP 10 x 50 (restarts)": {"iterations": 50, "restarts": 10},
    "PyVRP 10 x 500 (restarts)": {"iterations": 500, "restarts": 10},
}


def route_restarts(args) -> None:
    """The dataset's routes (PyVRP) per setting: mean objective gap to PyVRP at 10x the
    shipped iterations, and CPU seconds: whether restarts buy the route gap too."""
    reference = PyVrpSolver(iterations=5000)
    gaps = {name: [] for name in ROUTE_SETTINGS}
    cpu = dict.fromkeys(ROUTE_SETTINGS, 0.0)
    for index in range(args.instances):
        instance = generate("pctsptw", args.customers, SEED + index)
        best = reference.solve(instance).scaled_objective
        for name, options in ROUTE_SETTINGS.items():
            started = time.process_time()
            answer = PyVrpSolver(**options).solve(instance).scaled_objective
            cpu[name] += time.process_time() - started
            gaps[name].append(_gap_pct(answer, best))
    print(f"routes of {args.instances} PCTSPTW-{args.customers} instances, gap to PyVRP 5000:")
    for name in ROUTE_SETTINGS:
        print(f"  {name}: mean {np.mean(gaps[name]):+.2f} % (worst {max(gaps[name]):+.2f} %), "
              f"{cpu[name] / args.instances:.2f} CPU-s per route")  # fmt: skip


def residual_sizes(args) -> None:
    """Free customers of each step's compared TSPTW on the dataset's own routes (the route
    solver of ``configs/data/pctsptw50.yaml``): the share of steps the audit solves exactly
    (at most 12 free), and the share CP-SAT proves within about a second (at most 25)."""
    free = []
    for index in range(args.instances):
        instance, routes = dataset_routes(args.customers, index)
        route = routes[0]
        for step in range(1, len(route)):
            kept = kept_nodes(instance, routes, 0, step)
            free.append(len(kept) - len(set(route[:step])))
    free = np.asarray(free)
    print(f"compared TSPTW of {free.size} steps of {args.instances} PCTSPTW-{args.customers} "
          f"routes (PyVRP {dataset_route_options()}), free customers per step: median {np.median(free):g}")  # fmt: skip
    for bound in (12, 20, 25, 30, 40):
        print(f"  at most {bound:2d} free: {100 * np.mean(free <= bound):5.1f} % of the steps")


def fallback_error(args) -> None:
    """How often the audit's own PyVRP fallback (above 12 free customers) mislabels an edge,
    where a proven reference exists: on PCTSPTW routes of ``--fallback-customers`` customers
    (the config's route solver), the exact annotator as audits run it against the exact
    annotator with CP-SAT on every step."""
    n = args.fallback_customers
    audit, proven = ExactAnnotator(), ExactAnnotator(exact_tsptw_max_free=n)
    wrong = edges = unproven = 0
    cpu = {"audit": 0.0, "proven": 0.0}
    for index in range(args.instances):
        instance, routes = dataset_routes(n, index)
        found = {}
        try:
            for name, annotator in (("proven", proven), ("audit", audit)):
                started = time.process_time()
                found[name] = flat_labels(instance, routes, annotator)
                cpu[name] += time.process_time() - started
        except AnnotationError:  # a step CP-SAT did not prove within its limit: no reference
            unproven += 1
            continue
        wrong += int(np.sum(found["audit"] != found["proven"]))
        edges += found["audit"].size
    print(f"{args.instances - unproven} PCTSPTW-{n} routes ({unproven} more left out: a step not "
          f"proven within CP-SAT's 60 s), {edges} edges: the audit's labels (CP-SAT up to 12 free "
          f"customers, PyVRP 200 above) differ from proven ones (CP-SAT up to {n}) on {wrong} "
          f"({100 * (1 - wrong / max(edges, 1)):.2f} % agree); {cpu['audit']:.1f} against "
          f"{cpu['proven']:.1f} CPU-s")  # fmt: skip


#: the benchmark's parts, in the order they run (``--only`` picks one)
PARTS = {
    "agreement": agreement,
    "cpsat": cpsat_proofs,
    "windows": window_width,
    "lazy": lazy_proofs,
    "pctsp": pctsp_settings,
    "seeds": pctsp_seeds,
    "routes": route_restarts,
    "warm": warm_start,
    "residuals": residual_sizes,
    "fallback": fallback_error,
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=6)
    parser.add_argument("--customers", type=int, default=50)
    parser.add_argument("--cpsat-routes", type=int, default=2)
    parser.add_argument("--cpsat-seconds", type=float, default=10.0)
    parser.add_argument("--lazy-seconds", type=float, default=30.0)
    parser.add_argument("--fallback-customers", type=int, default=20)
    parser.add_argument(
        "--pctsp-settings", nargs="+", choices=list(PCTSP_SETTINGS), default=list(PCTSP_SETTINGS),
        help="the labels' PCTSP settings that --only pctsp compares",
    )  # fmt: skip
    parser.add_argument(
        "--only",
        choices=list(PARTS),
        help="run one part",
    )
    args = parser.parse_args()
    for name, part in PARTS.items():
        if args.only in (None, name):
            part(args)


if __name__ == "__main__":
    main()
