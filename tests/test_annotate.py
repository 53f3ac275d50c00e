"""Edge annotator: labels known by construction, brute-force oracle, fast path == per-step."""

from __future__ import annotations

import itertools
import os

import numpy as np
import pytest

from rex.annotate import AnnotationError, annotate, class_ratio_per_step, kept_nodes, make_annotator
from rex.errors import RouteError, UnsupportedError
from rex.problems import (
    CVRPInstance,
    PCTSPInstance,
    PCTSPTWInstance,
    TSPTWInstance,
    generate,
    split_flat_route,
)
from rex.problems.compared import CLASS_NAMES, COMPARED, compared_instance
from rex.problems.scaling import IntegerData
from rex.solvers import OrToolsSolver, make_solver

ROUTE_SOLVER = OrToolsSolver(time_limit=None, solution_limit=60)
# four corners of a square plus a node just off the depot: the TSP goes around the square
SQUARE = [[0, 0], [0, 1], [1, 1], [1, 0], [0.5, 0.05]]


def test_tsptw_window_forcing_a_detour_is_the_only_time_window_edge():
    """Corner 2 of the square closes early: only the detour to it is time-window priority."""
    inst = TSPTWInstance(coords=SQUARE[:4], windows=[[0, 100], [0, 100], [0, 1.5], [0, 100]])
    route = (0, 2, 3, 1, 0)  # the TSP would go round the square (0-1-2-3-0 or reversed)
    assert inst.evaluate([route]).feasible
    # after the detour, 2-3-1-0 ties with 2-1-3-0, so it agrees with some optimal continuation
    assert annotate(inst, [route], "exact").labels[0] == (1, 0, 0, 0)


def test_tsptw_without_binding_windows_is_all_route_length():
    """With windows that never bind, every TSPTW edge is labelled route length."""
    inst = TSPTWInstance(coords=SQUARE, windows=[[0, 100]] * 5)
    sol = ROUTE_SOLVER.solve(inst)
    assert set(annotate(inst, sol, "exact").labels[0]) == {0}


def test_pctsp_skipping_a_cheap_far_node_is_prize_penalty_priority():
    """Node 2 is far and its penalty tiny: the route skips it.

    The compared TSP covers every node (as in the reference code), so the edges that avoid
    corner 2 (3 -> 1 instead of 3 -> 2, and the return) are prize/penalty priority.
    """
    inst = PCTSPInstance(
        coords=SQUARE, prizes=[0, 0.3, 0.01, 0.3, 0.3], penalties=[0, 5, 0.001, 5, 5], min_prize=0.5
    )
    sol = ROUTE_SOLVER.solve(inst)
    assert sol.route == (0, 4, 3, 1, 0)
    assert annotate(inst, sol, "exact").labels[0] == (0, 0, 1, 1)


def square_pctsptw() -> PCTSPTWInstance:
    """The square with corner 2 closing early and node 3 cheap to skip."""
    return PCTSPTWInstance(
        coords=SQUARE,
        prizes=[0, 0.3, 0.3, 0.01, 0.3],
        penalties=[0, 5, 5, 0.001, 5],
        min_prize=0.5,
        windows=[[0, 100], [0, 100], [0, 1.5], [0, 100], [0, 100]],
    )


def test_pctsptw_edges_of_each_class():
    """A TSP-optimal edge is 0, an early-closing detour 1, a prize-driven skip 2."""
    inst = square_pctsptw()
    route = (0, 2, 1, 4, 0)
    assert inst.evaluate([route]).feasible
    labels = annotate(inst, [route], "exact").labels[0]
    assert labels[0] == 1  # only the window explains going to the far corner first
    assert labels[-1] == 2  # returning before node 3 is explained by neither TSP nor TSPTW


def test_cvrp_return_forced_by_capacity_is_capacity_priority():
    """A CVRP return to the depot is capacity priority only while customers that fit are left."""
    inst = CVRPInstance(coords=SQUARE, demands=[0, 5, 5, 5, 5], capacity=10)
    routes = split_flat_route((0, 4, 3, 0, 2, 1, 0))
    labels = annotate(inst, routes, "exact").labels
    assert labels[0][-1] == 0  # full: going home agrees with the TSP over what still fits
    inst_roomy = CVRPInstance(coords=SQUARE, demands=[0, 2, 2, 2, 2], capacity=10)
    labels = annotate(inst_roomy, routes, "exact").labels
    assert labels[0][-1] == 1  # room left for 2 and 1: returning is capacity priority


def test_kept_nodes_follow_each_problem():
    """The compared problem keeps what still fits or is reachable, not earlier vehicles' customers."""
    inst = CVRPInstance(coords=SQUARE, demands=[0, 5, 5, 4, 2], capacity=10)
    routes = split_flat_route((0, 4, 3, 0, 2, 1, 0))
    assert kept_nodes(inst, routes, 0, 2).tolist() == [0, 1, 2, 3, 4]  # remaining 8 >= 5
    assert kept_nodes(inst, routes, 0, 3).tolist() == [0, 3, 4]  # remaining 4 < 5
    assert kept_nodes(inst, routes, 1, 1).tolist() == [0, 1, 2]  # earlier vehicle's customers go
    tw = TSPTWInstance(coords=SQUARE, windows=[[0, 100], [0, 100], [0, 1.5], [0, 100], [0, 100]])
    assert kept_nodes(tw, [(0, 1, 2, 3, 4, 0)], 0, 2).tolist() == [0, 1, 3, 4]  # 2 unreachable


def test_reference_kept_rule_keeps_other_vehicles_customers_that_fit():
    """The reference code's CVRP kept set: customers of earlier vehicles stay when they fit."""
    inst = CVRPInstance(coords=SQUARE, demands=[0, 5, 5, 4, 2], capacity=10)
    routes = split_flat_route((0, 4, 3, 0, 2, 1, 0))
    assert kept_nodes(inst, routes, 1, 1, "reference").tolist() == [0, 1, 2, 3, 4]
    assert kept_nodes(inst, routes, 1, 2, "reference").tolist() == [0, 1, 2, 3, 4]  # 5 left >= 5
    assert kept_nodes(inst, routes, 1, 3, "reference").tolist() == [0, 1, 2]  # 0 left: none fit
    tw = TSPTWInstance(coords=SQUARE, windows=[[0, 100], [0, 100], [0, 1.5], [0, 100], [0, 100]])
    route = [(0, 1, 2, 3, 4, 0)]
    assert kept_nodes(tw, route, 0, 2, "reference").tolist() == kept_nodes(tw, route, 0, 2).tolist()
    with pytest.raises(UnsupportedError, match="unknown kept rule 'others': expected one of"):
        kept_nodes(inst, routes, 1, 1, "others")
    with pytest.raises(UnsupportedError, match="unknown kept rule 'others'"):
        make_annotator("lkh", kept_rule="others")


def test_reference_labels_of_a_vehicle_do_not_depend_on_the_other_vehicles():
    """Under the reference rule each vehicle is labelled as if alone: reordering vehicles
    permutes the labels; under rex's rule a later vehicle's labels change with the order."""
    changed = 0
    for seed in range(6):
        inst = generate("cvrp", 12, 700 + seed)
        routes = ROUTE_SOLVER.solve(inst).routes
        if len(routes) < 2:
            continue
        flipped = routes[::-1]
        for rule in ("reference", "unserved"):
            a = annotate(inst, routes, make_annotator("exact", kept_rule=rule)).labels
            b = annotate(inst, flipped, make_annotator("exact", kept_rule=rule)).labels
            if rule == "reference":
                assert a == b[::-1], seed
            else:
                changed += a != b[::-1]
    assert changed > 0  # the two rules are different tasks


def oracle_labels(inst, routes, vehicle, rule="unserved") -> tuple[int, ...]:
    """Independent labels: enumerate every completion on the kept nodes."""
    cost = IntegerData(inst).cost
    route = routes[vehicle]
    labels = []
    for t in range(1, len(route)):
        kept = kept_nodes(inst, routes, vehicle, t, rule).tolist()
        prefix = route[:t]
        free = [j for j in kept if j not in prefix]
        label = len(COMPARED[inst.problem])
        for k, kind in enumerate(COMPARED[inst.problem]):
            best, best_with_edge = None, None
            for order in itertools.permutations(free):
                tour = (*prefix, *order, 0)
                if kind == "tsptw":
                    sub = compared_instance(inst, np.array(kept), "tsptw")
                    local = {v: i for i, v in enumerate(kept)}
                    if not sub.evaluate([[local[v] for v in tour]]).feasible:
                        continue
                value = int(sum(cost[a, b] for a, b in itertools.pairwise(tour)))
                best = value if best is None else min(best, value)
                if tour[t] == route[t]:
                    best_with_edge = value if best_with_edge is None else min(best_with_edge, value)
            if best is not None and best_with_edge == best:
                label = k
                break
        labels.append(label)
    return tuple(labels)


@pytest.mark.parametrize("problem", ["tsptw", "pctsp", "pctsptw", "cvrp"])
def test_exact_labels_equal_brute_force_enumeration(problem):
    """Exact labels equal those of enumerating every completion, on 8 instances of each problem."""
    for seed in range(8):
        inst = generate(problem, 7, seed)
        sol = ROUTE_SOLVER.solve(inst)
        labels = annotate(inst, sol, "exact")
        for v in range(len(sol.routes)):
            assert labels.labels[v] == oracle_labels(inst, sol.routes, v), (problem, seed, v)


def test_exact_labels_under_the_reference_rule_equal_brute_force_enumeration():
    """Under the reference CVRP rule, exact labels equal brute-force enumeration's."""
    for seed in range(8):
        inst = generate("cvrp", 7, seed)
        sol = ROUTE_SOLVER.solve(inst)
        labels = annotate(inst, sol, make_annotator("exact", kept_rule="reference"))
        for v in range(len(sol.routes)):
            expected = oracle_labels(inst, sol.routes, v, "reference")
            assert labels.labels[v] == expected, (seed, v)


def oracle_reference_pctsptw(inst, route) -> tuple[int, ...]:
    """Independent labels under the reference code's PCTSPTW rule: TSP, then PCTSP over the
    reachable nodes, each by enumerating every subset and order of the free kept nodes."""
    names = CLASS_NAMES["pctsptw"]
    labels = []
    for t in range(1, len(route)):
        kept = kept_nodes(inst, [route], 0, t)
        local = {int(v): i for i, v in enumerate(kept)}
        prefix, edge_head = tuple(local[v] for v in route[:t]), local[route[t]]
        label = names.index("time_window")  # explained by neither: only the windows
        for kind, agreeing in (("tsp", "route_length"), ("pctsp", "prize_penalty")):
            sub = compared_instance(inst, kept, kind)
            data = IntegerData(sub)
            free = [j for j in range(1, sub.num_nodes) if j not in prefix]
            sizes = [len(free)] if kind == "tsp" else range(len(free) + 1)
            need = data.prize_still_needed(prefix) if kind == "pctsp" else 0
            best, best_with_edge = None, None
            for size in sizes:
                for subset in itertools.combinations(free, size):
                    if kind == "pctsp" and data.prizes[list(subset)].sum() < need:
                        continue
                    for order in itertools.permutations(subset):
                        tour = (*prefix, *order, 0)
                        value = data.objective([tour])
                        best = value if best is None else min(best, value)
                        if tour[t] == edge_head:
                            best_with_edge = (
                                value if best_with_edge is None else min(best_with_edge, value)
                            )
            if best is not None and best_with_edge == best:
                label = names.index(agreeing)
                break
        labels.append(label)
    return tuple(labels)


def test_exact_labels_under_the_reference_pctsptw_rule_equal_brute_force_enumeration():
    """pctsptw_compared="pctsp": every exact label is the enumeration's; all three classes
    occur, and some edges are labelled otherwise than by rex's TSPTW rule."""
    reference = make_annotator("exact", pctsptw_compared="pctsp")
    seen, differs = set(), 0
    for seed in range(10):
        inst = generate("pctsptw", 7, seed)
        sol = ROUTE_SOLVER.solve(inst)
        labels = annotate(inst, sol, reference).labels[0]
        assert labels == oracle_reference_pctsptw(inst, sol.route), seed
        seen.update(labels)
        differs += sum(
            a != b for a, b in zip(labels, annotate(inst, sol, "exact").labels[0], strict=True)
        )
    assert seen == {0, 1, 2} and differs > 0


def test_reference_pctsptw_rule_on_the_square():
    """The window-driven first edge agrees with neither (time_window); the return that skips
    the cheap node 3 agrees with the PCTSP (prize_penalty), as under rex's rule."""
    inst = square_pctsptw()
    names = CLASS_NAMES["pctsptw"]
    for name in ("exact", "lkh"):
        labels = annotate(inst, [(0, 2, 1, 4, 0)], make_annotator(name, pctsptw_compared="pctsp"))
        named = labels.named()[0]
        assert named[0] == "time_window" and named[-1] == "prize_penalty", name
        assert labels.class_names == names


def test_heuristic_reference_pctsptw_labels_agree_with_exact_and_fast_equals_per_step():
    """LKH + PyVRP PCTSP labels equal the exact ones on PCTSPTW-12 routes; the fast path
    changes no exact label and saves solves."""
    lkh = make_annotator("lkh", pctsptw_compared="pctsp")
    fast = make_annotator("exact", "fast", pctsptw_compared="pctsp")
    per_step = make_annotator("exact", "per_step", pctsptw_compared="pctsp")
    for seed in range(5):
        inst = generate("pctsptw", 12, 700 + seed)
        sol = make_solver("pyvrp", iterations=100).solve(inst)
        exact = annotate(inst, sol, fast)
        slow = annotate(inst, sol, per_step)
        assert annotate(inst, sol, lkh).labels == exact.labels == slow.labels, seed
        assert exact.solves <= slow.solves


def test_an_unknown_pctsptw_compared_problem_is_refused_by_name():
    """A bad rule names itself and the choices; the describe line names the reference rule."""
    with pytest.raises(UnsupportedError, match=r"'cvrp'.*expected one of \['tsptw', 'pctsp'\]"):
        make_annotator("lkh", pctsptw_compared="cvrp")
    assert (
        "PCTSPTW compared with the PCTSP"
        in make_annotator("exact", pctsptw_compared="pctsp").describe()
    )
    assert "PCTSP by pyvrp" in make_annotator("lkh", pctsptw_compared="pctsp").describe()


def test_describe_names_the_solvers_of_the_problems_compared():
    """A card's annotator line names only what its problem solves: no TSPTW solver for TSPTW
    (compared with the TSP alone), the exact PCTSP under the reference PCTSPTW rule."""
    tsptw = make_annotator("lkh").describe("tsptw")
    assert tsptw.startswith("lkh (fast): TSP compared problems by lkh (") and "TSPTW" not in tsptw
    assert "TSPTW by pyvrp" in make_annotator("lkh").describe("pctsptw")
    exact = make_annotator("exact", pctsptw_compared="pctsp").describe("pctsptw")
    assert "PCTSP by exact_pctsp (dp_max=12" in exact and "exact_tsptw" not in exact
    assert "exact_tsptw up to 12 free customers" in make_annotator("exact").describe("pctsptw")


EQUIVALENCE_ROUTES = int(os.environ.get("REX_EQUIVALENCE_ROUTES", "12"))


@pytest.mark.slow
@pytest.mark.parametrize("problem", ["tsptw", "pctsp", "pctsptw", "cvrp"])
def test_fast_path_equals_per_step_for_exact(problem):
    """The fast path's reuse never changes an exact label (REX_EQUIVALENCE_ROUTES=200 for the full check)."""
    fast, per_step = make_annotator("exact", "fast"), make_annotator("exact", "per_step")
    for seed in range(EQUIVALENCE_ROUTES):
        inst = generate(problem, 20, 5000 + seed)
        sol = ROUTE_SOLVER.solve(inst)
        a, b = annotate(inst, sol, fast), annotate(inst, sol, per_step)
        assert a.labels == b.labels, (problem, seed)
        assert a.solves <= b.solves


@pytest.mark.parametrize("name", ["lkh", "ortools"])
def test_heuristic_fast_path_equals_its_per_step_on_tsptw(name):
    """A heuristic annotator's fast path labels as its per-step path does, with fewer solves."""
    for seed in range(4):
        inst = generate("tsptw", 15, seed)
        sol = ROUTE_SOLVER.solve(inst)
        fast = annotate(inst, sol, make_annotator(name, "fast"))
        slow = annotate(inst, sol, make_annotator(name, "per_step"))
        assert fast.labels == slow.labels and fast.solves < slow.solves


def test_a_tsp_route_that_meets_the_windows_saves_the_tsptw_solve(monkeypatch):
    """PCTSPTW: reusing a window-feasible TSP route as the TSPTW optimum changes no label."""
    from rex.annotate import HeuristicAnnotator

    cases = [generate("pctsptw", 20, seed) for seed in range(6)]
    cases = [(inst, make_solver("pyvrp", iterations=100).solve(inst)) for inst in cases]
    with_shortcut = [annotate(inst, sol, make_annotator("lkh")) for inst, sol in cases]
    monkeypatch.setattr(HeuristicAnnotator, "_tsp_meets_windows", staticmethod(lambda *a: None))
    without = [annotate(inst, sol, make_annotator("lkh")) for inst, sol in cases]
    assert [a.labels for a in with_shortcut] == [b.labels for b in without]
    assert sum(a.solves for a in with_shortcut) < sum(b.solves for b in without)


def test_pctsptw_heuristic_labels_with_warm_started_tsptw_solves_agree_with_exact():
    """LKH + hinted PyVRP (the datasets' labels) on PCTSPTW-20 routes: >= 99.5 % of exact."""
    cases = [generate("pctsptw", 20, 300 + seed) for seed in range(8)]
    cases = [(inst, make_solver("pyvrp", iterations=100).solve(inst)) for inst in cases]
    heuristic = [annotate(inst, sol, make_annotator("lkh")) for inst, sol in cases]
    exact = [annotate(inst, sol, "exact") for inst, sol in cases]
    flat = lambda labels: np.concatenate([np.concatenate(x.labels) for x in labels])  # noqa: E731
    a, b = flat(heuristic), flat(exact)
    assert len(set(b.tolist())) == 3  # all three classes occur
    assert np.mean(a == b) >= 0.995


def test_label_names_and_shapes():
    """Labels have one class per edge of each vehicle route, named by the problem's classes."""
    inst = generate("cvrp", 10, 1)
    sol = ROUTE_SOLVER.solve(inst)
    labels = annotate(inst, sol, "lkh")
    assert labels.class_names == CLASS_NAMES["cvrp"]
    assert [len(x) for x in labels.labels] == [len(r) - 1 for r in sol.routes]
    assert labels.named()[0][0] in CLASS_NAMES["cvrp"]


def test_infeasible_or_malformed_solutions_are_refused():
    """Malformed or infeasible routes, other problems and unknown annotators are refused by name."""
    inst = generate("tsptw", 6, 0)
    with pytest.raises(RouteError, match="must start and end at the depot"):
        annotate(inst, [(1, 2, 0)], "exact")
    with pytest.raises(RouteError, match="cannot annotate an infeasible solution"):
        annotate(inst, [(0, 1, 2, 0)], "exact")
    with pytest.raises(UnsupportedError, match="cannot annotate 'tsp'"):
        annotate(generate("tsp", 4, 0), [(0, 1, 2, 3, 4, 0)], "exact")
    with pytest.raises(UnsupportedError, match="unknown annotator 'gurobi'"):
        make_annotator("gurobi")
    with pytest.raises(UnsupportedError, match="unknown strategy 'lazy'"):
        make_annotator("exact", "lazy")


def test_failed_solve_names_instance_vehicle_and_step():
    """A compared problem that cannot be solved fails naming the instance, vehicle and step."""
    inst = generate("cvrp", 8, 0)
    sol = ROUTE_SOLVER.solve(inst)
    annotator = make_annotator("exact")
    annotator.tsp.options = type(annotator.tsp.options)(
        brute_force_max=0, dp_max=0, time_limit=1e-9
    )
    with pytest.raises(AnnotationError, match=r"instance seed-7, vehicle 0, step 1: exact failed"):
        annotate(inst, sol, annotator, instance_id="seed-7")


def test_class_ratio_per_step():
    """Class ratios per step count only the routes that reach that step."""
    ratio = class_ratio_per_step([(0, 1, 1), (1, 1), (0,)], 2)
    assert ratio.tolist() == [[2 / 3, 1 / 3], [0, 1], [0, 1]]


def test_pctsp_solver_options_override_the_annotators_default_pctsp_solver():
    """``pctsp_solver`` sets the reference rule's PCTSP solver on top of its defaults (200
    iterations); the exact annotator refuses it, naming the option."""
    lkh = make_annotator("lkh", pctsptw_compared="pctsp", pctsp_solver={"restarts": 3})
    assert (lkh.pctsp_solver.options.iterations, lkh.pctsp_solver.options.restarts) == (200, 3)
    assert "restarts=3" in lkh.describe("pctsptw")
    with pytest.raises(UnsupportedError, match="pctsp_solver"):
        make_annotator("exact", pctsptw_compared="pctsp", pctsp_solver={"restarts": 3})
    with pytest.raises(UnsupportedError, match="restarts"):
        make_annotator("lkh", pctsptw_compared="pctsp", pctsp_solver={"restarts": 0})


@pytest.mark.slow
def test_best_known_turns_a_beaten_disagreement_into_the_exact_label_at_no_extra_solve():
    """PCTSP-50 seed 70004, step 7: LKH's compared route lies 1.2 % above the optimum and
    leaves the actual edge; the next step's solve through that edge is cheaper, so with
    ``best_known`` the step agrees, as the exact label says. Nothing else changes."""
    from pipeline.dataset.config import load_config
    from pipeline.dataset.samples import ShardTools

    config = load_config("configs/data/pctsp50.yaml")
    inst = generate("pctsp", 50, 70_004)
    solution = ShardTools.for_config(config).solver.solve(inst)
    plain = make_annotator("lkh", contract_prefix=True)
    best = make_annotator("lkh", contract_prefix=True, best_known=True)
    ours, theirs = annotate(inst, solution, plain), annotate(inst, solution, best)
    exact = annotate(inst, solution, "exact").labels[0]
    pairs = zip(ours.labels[0], theirs.labels[0], strict=True)
    changed = [t for t, (a, b) in enumerate(pairs) if a != b]
    assert changed == [6]  # step 7
    assert theirs.labels[0][6] == exact[6] == 0 != ours.labels[0][6]
    assert theirs.solves == ours.solves
    with pytest.raises(UnsupportedError, match="best_known"):
        make_annotator("exact", best_known=True)


def test_an_exact_step_out_of_time_fails_the_route_instead_of_labelling_it():
    """CP-SAT running out of time on a compared TSPTW proves nothing: the exact annotator
    raises, naming the step, where it used to read the time-out as "no order meets every
    window" and label the edge as disagreeing."""
    from rex.annotate import ExactAnnotator
    from rex.solvers import ExactTSPTWSolver, PyVrpSolver

    instance = generate("pctsptw", 25, 4)
    routes = PyVrpSolver(iterations=100).solve(instance).routes
    annotator = ExactAnnotator(exact_tsptw_max_free=30)
    annotator.tsptw_small = ExactTSPTWSolver(max_free=30, time_limit=0.001)
    with pytest.raises(AnnotationError, match=r"step \d+: exact failed: exact TSPTW not proven"):
        annotate(instance, routes, annotator)
