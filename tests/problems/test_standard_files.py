"""VRPLIB and TSPLIB files in and out: the file's distances, its depot, known optima."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from rex.cli import main
from rex.errors import InstanceError, RouteError
from rex.problems import CVRPInstance, TSPInstance
from rex.problems.io import load_instance, save_instance
from rex.problems.standard_files import read_solution, write_solution
from rex.solvers import make_solver

# depot listed third, to check it becomes node 0
CVRP_COORDS = [(10, 40), (80, 15), (40, 40), (0, 0), (75, 60), (55, 90)]
CVRP_DEMANDS = [3, 4, 0, 5, 2, 6]
CVRP_CAPACITY = 10
TSP_COORDS = [(0, 0), (13, 7), (27, 3), (31, 22), (18, 30), (6, 25), (22, 14), (9, 12)]


def nint_distance(a, b) -> int:
    return math.floor(math.hypot(a[0] - b[0], a[1] - b[1]) + 0.5)


def write_vrp(path):
    lines = ["NAME : small", "TYPE : CVRP", f"DIMENSION : {len(CVRP_COORDS)}"]
    lines += ["EDGE_WEIGHT_TYPE : EUC_2D", f"CAPACITY : {CVRP_CAPACITY}", "NODE_COORD_SECTION"]
    lines += [f"{i + 1} {x} {y}" for i, (x, y) in enumerate(CVRP_COORDS)]
    lines += ["DEMAND_SECTION", *[f"{i + 1} {q}" for i, q in enumerate(CVRP_DEMANDS)]]
    lines += ["DEPOT_SECTION", "3", "-1", "EOF"]
    path.write_text("\n".join(lines) + "\n")


def cvrp_optimum() -> int:
    """Brute force: every customer order, split optimally into capacity-feasible trips."""
    depot = 2
    customers = [i for i in range(len(CVRP_COORDS)) if i != depot]
    d = {(a, b): nint_distance(CVRP_COORDS[a], CVRP_COORDS[b]) for a in range(6) for b in range(6)}
    best = math.inf
    for order in itertools.permutations(customers):
        cost = [0.0] + [math.inf] * len(order)  # cost[k]: first k customers served
        for k in range(1, len(order) + 1):
            for j in range(k):
                trip = order[j:k]
                if sum(CVRP_DEMANDS[c] for c in trip) > CVRP_CAPACITY:
                    continue
                length = d[depot, trip[0]] + d[trip[-1], depot]
                length += sum(d[a, b] for a, b in itertools.pairwise(trip))
                cost[k] = min(cost[k], cost[j] + length)
        best = min(best, cost[-1])
    return int(best)


def tsp_optimum() -> int:
    d = [[nint_distance(a, b) for b in TSP_COORDS] for a in TSP_COORDS]
    return min(
        d[0][p[0]] + d[p[-1]][0] + sum(d[a][b] for a, b in itertools.pairwise(p))
        for p in itertools.permutations(range(1, len(TSP_COORDS)))
    )


def test_a_vrplib_file_means_its_own_distances_and_depot(tmp_path):
    """A VRPLIB file keeps its depot, rounded distances and capacity, and reaches its optimum."""
    write_vrp(tmp_path / "small.vrp")
    inst = load_instance(tmp_path / "small.vrp")
    assert isinstance(inst, CVRPInstance) and inst.capacity == CVRP_CAPACITY
    assert tuple(inst.coords[0]) == CVRP_COORDS[2] and inst.demands[0] == 0
    assert inst.distances[0, 1] == nint_distance(CVRP_COORDS[2], CVRP_COORDS[0])
    solution = make_solver("pyvrp", iterations=500).solve(inst)
    assert inst.evaluate(solution.routes).objective == cvrp_optimum()


def test_rex_solve_and_annotate_read_vrplib_instances_and_solutions(tmp_path, capsys):
    """rex solve and annotate read VRPLIB instances and .sol files, and write them back."""
    write_vrp(tmp_path / "small.vrp")
    assert main(["solve", "--instance", str(tmp_path / "small.vrp"), "--solver", "pyvrp"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["objective"] == cvrp_optimum()
    inst = load_instance(tmp_path / "small.vrp")
    write_solution(report["routes"], tmp_path / "small.sol", cost=report["objective"])
    assert read_solution(tmp_path / "small.sol", inst) == tuple(map(tuple, report["routes"]))
    code = main(
        [
            "annotate",
            "--instance",
            str(tmp_path / "small.vrp"),
            "--solution",
            str(tmp_path / "small.sol"),
            "--annotator",
            "exact",
        ]
    )
    assert code == 0
    labels = json.loads(capsys.readouterr().out)["labels"]
    assert [len(x) for x in labels] == [len(r) - 1 for r in report["routes"]]


def test_a_tsplib_file_reaches_its_known_optimum(tmp_path):
    """A TSPLIB file loads as a TSP and solves to its known optimum."""
    lines = ["NAME : eight", "TYPE : TSP", f"DIMENSION : {len(TSP_COORDS)}"]
    lines += ["EDGE_WEIGHT_TYPE : EUC_2D", "NODE_COORD_SECTION"]
    lines += [f"{i + 1} {x} {y}" for i, (x, y) in enumerate(TSP_COORDS)] + ["EOF"]
    (tmp_path / "eight.tsp").write_text("\n".join(lines) + "\n")
    inst = load_instance(tmp_path / "eight.tsp")
    assert isinstance(inst, TSPInstance)
    route = make_solver("exact").solve(inst).route
    assert inst.evaluate([route]).objective == tsp_optimum()


@pytest.mark.parametrize("problem", ["tsp", "cvrp"])
def test_written_files_read_back_to_the_same_optimal_routes(tmp_path, problem):
    """Instances written as TSPLIB or VRPLIB read back to the same routes."""
    inst = (TSPInstance if problem == "tsp" else CVRPInstance).generate(7, seed=4)
    path = save_instance(inst, tmp_path / f"x.{'tsp' if problem == 'tsp' else 'vrp'}")
    back = load_instance(path)
    assert np.allclose(back.distances, np.rint(inst.distances * 1e6))
    solver = make_solver("exact") if problem == "tsp" else make_solver("pyvrp", iterations=300)
    assert solver.solve(back).routes == solver.solve(inst).routes


def test_unsupported_and_broken_files_are_named(tmp_path):
    """An unsupported VRPLIB type and a broken .sol file are errors naming the file or the fault."""
    (tmp_path / "a.vrp").write_text("NAME : a\nTYPE : VRPTW\nDIMENSION : 2\nEOF\n")
    with pytest.raises(InstanceError, match=r"a\.vrp"):
        load_instance(tmp_path / "a.vrp")
    write_vrp(tmp_path / "small.vrp")
    (tmp_path / "bad.sol").write_text("Route #1: 1 1 2\n")
    with pytest.raises(RouteError, match="visited twice"):
        read_solution(tmp_path / "bad.sol", load_instance(tmp_path / "small.vrp"))


def test_rex_explain_reads_vrplib_instance_and_solution(tmp_path, capsys):
    """rex explain answers a question about a VRPLIB instance and its solution."""
    write_vrp(tmp_path / "small.vrp")
    inst = load_instance(tmp_path / "small.vrp")
    solution = make_solver("pyvrp", iterations=300).solve(inst)
    write_solution(solution.routes, tmp_path / "small.sol")
    first = solution.routes[0]
    alternative = first[2] if len(first) > 3 else solution.routes[1][1]  # not the first stop
    code = main(
        ["explain", "--instance", str(tmp_path / "small.vrp"), "--solution",
         str(tmp_path / "small.sol"), "--vehicle", "0", "--step", "1", "--node", str(alternative),
         "--json", "--no-picture"]
    )  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 0, err
    answer = json.loads(out)
    assert answer["actual_routes"] == [list(r) for r in solution.routes]
    assert answer["counterfactual_routes"][0][:2] == [0, alternative]


VRP = """NAME : t
TYPE : CVRP
DIMENSION : 6
EDGE_WEIGHT_TYPE : EUC_2D
CAPACITY : 10
NODE_COORD_SECTION
1 0 0
2 1 0
3 0 1
4 1 1
5 2 0
6 0 2
DEMAND_SECTION
1 0
2 1
3 2
4 3
5 2
6 1
DEPOT_SECTION
1
-1
EOF
"""


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda t: t.split("DEMAND_SECTION")[0] + "DEPOT_SECTION\n1\n-1\nEOF\n",
            "no DEMAND_SECTION",
        ),
        (lambda t: t.replace("CAPACITY : 10\n", ""), "no CAPACITY"),
        (
            lambda t: t.replace("DEPOT_SECTION\n1\n", "DEPOT_SECTION\n9\n"),
            "DEPOT_SECTION names node 9, but the file has 6 nodes",
        ),
        (  # found by the input fuzzer: int(inf) was an OverflowError
            lambda t: t.replace("DEPOT_SECTION\n1\n", "DEPOT_SECTION\n1e309\n"),
            "DEPOT_SECTION names inf; expected a node id",
        ),
        (
            lambda t: t.replace("DIMENSION : 6", "DIMENSION : 9"),
            "DIMENSION 9, but the file describes 6 nodes",
        ),
        (
            lambda t: t.replace("DIMENSION : 6", "DIMENSION : 1e309"),
            "DIMENSION inf, but the file describes 6 nodes",
        ),
        (  # read as a float, then past int64 (found by the input fuzzer)
            lambda t: t.replace("CAPACITY : 10", "CAPACITY : 9223372036854775296"),
            "CAPACITY value 9.22337e\\+18 does not fit a 64-bit integer",
        ),
        (
            lambda t: t.replace("3 2\n4 3", "3 1e19\n4 3"),
            "DEMAND_SECTION value 1e\\+19 does not fit a 64-bit integer",
        ),
        (
            lambda t: t.replace("3 2\n4 3", "3 2.5\n4 3"),
            "DEMAND_SECTION value 2.5 is not a whole number",
        ),
    ],
)
def test_a_malformed_vrplib_file_is_one_error_naming_the_section(tmp_path, edit, message):
    """Missing or inconsistent VRPLIB sections are refused by name, not with a traceback."""
    from rex.errors import InstanceError
    from rex.problems.standard_files import read_standard

    good = tmp_path / "good.vrp"
    good.write_text(VRP)
    assert read_standard(good).customers == 5  # the file itself is fine
    bad = tmp_path / "bad.vrp"
    bad.write_text(edit(VRP))
    with pytest.raises(InstanceError, match=message):
        read_standard(bad)
