"""The rex command line: JSON on success, exit status 2 and one line on bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from rex.cli import main
from rex.problems import generate
from rex.problems.io import save_instance


def run_cli(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_prints_one_json_object(capsys):
    code, out, _ = run_cli(
        capsys,
        "solve",
        "--problem",
        "tsptw",
        "--customers",
        "12",
        "--seed",
        "3",
        "--solver",
        "ortools",
        "--solution-limit",
        "30",
        "--prefix",
        "0",
    )
    report = json.loads(out)
    assert code == 0 and report["feasible"] and report["solver"] == "ortools"
    route = report["routes"][0]
    assert route[0] == route[-1] == 0 and sorted(route[1:-1]) == list(range(1, 13))
    assert len(report["states"][0]) == len(route) and "time" in report["states"][0][1]
    inst = generate("tsptw", 12, 3)
    assert report["objective"] == pytest.approx(inst.evaluate([route]).objective)


def test_solve_with_prefix_and_exact_solver(capsys):
    code, out, _ = run_cli(
        capsys,
        "solve",
        "--problem",
        "tsp",
        "--customers",
        "9",
        "--solver",
        "exact",
        "--prefix",
        "0,5,3",
    )
    report = json.loads(out)
    assert code == 0 and report["routes"][0][:3] == [0, 5, 3] and report["proven_optimal"]


def test_instance_file_and_evaluate(tmp_path, capsys):
    path = save_instance(generate("cvrp", 6, 2), tmp_path / "inst.npz")
    code, out, _ = run_cli(
        capsys, "solve", "--instance", str(path), "--solver", "ortools", "--solution-limit", "20"
    )
    solved = json.loads(out)
    flat = [0] + [v for r in solved["routes"] for v in r[1:]]
    code, out, _ = run_cli(
        capsys, "evaluate", "--instance", str(path), "--route", ",".join(map(str, flat))
    )
    assert code == 0 and json.loads(out)["objective"] == pytest.approx(solved["objective"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["solve", "--problem", "tsp", "--prefix", "0,3,3"], "visits node 3 twice"),
        (["solve", "--problem", "tsp", "--prefix", "0,x"], "route item 'x' is not a node id"),
        (["solve", "--problem", "tsptw", "--solver", "lkh"], "does not serve 'tsptw'"),
        (
            ["solve", "--problem", "tsp", "--solver", "lkh", "--solution-limit", "3"],
            "does not apply to solver 'lkh'",
        ),
        (["solve", "--instance", "/nonexistent.json"], "does not exist"),
        (["solve"], "give --problem"),
        (
            ["evaluate", "--problem", "tsp", "--customers", "3", "--route", "0,1,1,0"],
            "visited twice",
        ),
    ],
)
def test_bad_input_is_one_line_with_status_2(capsys, args, message):
    code, out, err = run_cli(capsys, *args)
    assert code == 2 and out == ""
    assert message in err and err.count("\n") == 1


def test_usage_errors_exit_2_without_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "rex.cli", "solve", "--problem", "vrptw"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "invalid choice: 'vrptw'" in proc.stderr and proc.stderr.count("\n") == 1


def test_annotate_and_whynot_commands(capsys):
    code, out, _ = run_cli(
        capsys,
        "annotate",
        "--problem",
        "tsptw",
        "--customers",
        "10",
        "--seed",
        "3",
        "--annotator",
        "exact",
    )
    report = json.loads(out)
    assert code == 0 and report["class_names"] == ["route_length", "time_window"]
    route = report["routes"][0]
    assert len(report["labels"][0]) == len(route) - 1
    text = ",".join(map(str, route))
    code, out, _ = run_cli(
        capsys,
        "whynot",
        "--problem",
        "tsptw",
        "--customers",
        "10",
        "--seed",
        "3",
        "--route",
        text,
        "--step",
        "2",
        "--node",
        str(route[3]),
    )
    answer = json.loads(out)
    assert code == 0 and answer["counterfactual"]["routes"][0][:3] == [*route[:2], route[3]]
    code, _, err = run_cli(
        capsys,
        "whynot",
        "--problem",
        "tsptw",
        "--customers",
        "10",
        "--seed",
        "3",
        "--route",
        text,
        "--step",
        "2",
        "--node",
        str(route[1]),
    )
    assert code == 2 and "already visited before step 2" in err
