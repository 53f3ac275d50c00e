"""The rex command line: JSON on success, exit status 2 and one line on bad input."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from rex.cli import main
from rex.problems import generate
from rex.problems.io import save_instance
from tests.conftest import run_watching_torch


def run_cli(capsys, *args):
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_prints_one_json_object(capsys):
    """rex solve prints one JSON object with the routes and their objective."""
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
    """rex solve --prefix keeps the given start and completes it exactly."""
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
    """A saved instance solves from its file, and rex evaluate gives the route the same objective."""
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
    """Bad arguments get one line naming the value and exit status 2."""
    code, out, err = run_cli(capsys, *args)
    assert code == 2 and out == ""
    assert message in err and err.count("\n") == 1


def test_usage_errors_exit_2_without_traceback():
    """An unknown problem is a one-line usage error, with no traceback."""
    proc = subprocess.run(
        [sys.executable, "-m", "rex.cli", "solve", "--problem", "vrptw"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "invalid choice: 'vrptw'" in proc.stderr and proc.stderr.count("\n") == 1


def test_ctrl_c_during_a_solve_is_one_line_and_status_130(capsys, ctrl_c_after):
    """Ctrl-C while OR-Tools searches: "interrupted", exit 130, no JSON and no traceback."""
    ctrl_c_after(0.5)
    code, out, err = run_cli(
        capsys, "solve", "--problem", "tsp", "--customers", "150", "--solver", "ortools",
        "--time-limit", "3", "--metaheuristic", "GUIDED_LOCAL_SEARCH",
    )  # fmt: skip
    assert code == 130 and out == ""
    assert err.strip() == "rex solve: interrupted (Ctrl-C)"


def test_annotate_kept_rule_follows_the_reference_code_on_cvrp(capsys):
    """--kept-rule reference labels a later vehicle as if alone: its labels change."""
    args = ["annotate", "--problem", "cvrp", "--customers", "12", "--annotator", "exact"]
    reports = {}
    for rule in ("unserved", "reference"):
        for seed in range(4):
            code, out, _ = run_cli(capsys, *args, "--seed", str(700 + seed), "--kept-rule", rule)
            assert code == 0
            reports[rule, seed] = json.loads(out)
    assert all(r["kept_rule"] == rule for (rule, _), r in reports.items())
    assert any(
        reports["unserved", s]["labels"] != reports["reference", s]["labels"] for s in range(4)
    )
    with pytest.raises(SystemExit) as exited:
        main([*args, "--kept-rule", "others"])
    assert exited.value.code == 2 and "invalid choice: 'others'" in capsys.readouterr().err


def test_annotate_pctsptw_compared_follows_the_reference_code(capsys):
    """--pctsptw-compared pctsp labels by the reference code's PCTSP: some labels change."""
    args = ["annotate", "--problem", "pctsptw", "--customers", "14", "--annotator", "lkh"]
    reports = {}
    for kind in ("tsptw", "pctsp"):
        for seed in range(2):
            code, out, _ = run_cli(
                capsys, *args, "--seed", str(900 + seed), "--pctsptw-compared", kind
            )
            assert code == 0
            reports[kind, seed] = json.loads(out)
    assert all(r["pctsptw_compared"] == kind for (kind, _), r in reports.items())
    assert any(reports["tsptw", s]["labels"] != reports["pctsp", s]["labels"] for s in range(2))
    with pytest.raises(SystemExit) as exited:
        main([*args, "--pctsptw-compared", "cvrp"])
    assert exited.value.code == 2 and "invalid choice: 'cvrp'" in capsys.readouterr().err


def test_annotate_and_whynot_commands(capsys):
    """rex annotate labels every edge and rex whynot compares the route with a counterfactual."""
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
    whynot = ["whynot", "--problem", "tsptw", "--customers", "10", "--seed", "3", "--route", text,
              "--step", "2", "--node"]  # fmt: skip
    code, out, _ = run_cli(capsys, *whynot, str(route[3]))
    answer = json.loads(out)
    assert code == 0 and answer["counterfactual"]["routes"][0][:3] == [*route[:2], route[3]]
    code, _, err = run_cli(capsys, *whynot, str(route[1]))
    assert code == 2 and "already visited before step 2" in err


KYOTO_QUESTION = (
    "Why do we visit Ginkaku-ji Temple after Fushimi-Inari Shrine, instead of Kiyomizu-dera?"
)


def test_explain_kyoto_prints_the_answer_and_draws_it(capsys, tmp_path):
    """The paper's demo question: the text names the missed Geishinkan tour; a PNG is written."""
    picture = tmp_path / "kyoto.png"
    code, out, _ = run_cli(
        capsys, "explain", "--demo", "kyoto", KYOTO_QUESTION, "--picture", str(picture)
    )
    assert code == 0
    assert "can no longer reach Kyoto Geishinkan within its window 10:30-11:30" in out
    assert picture.read_bytes()[:4] == b"\x89PNG" and f"picture: {picture}" in out


def test_explain_on_a_terminal_is_plain_text_with_units_and_writes_no_file_unasked(
    capsys, tmp_path, monkeypatch
):
    """Plain text by default (Markdown with --format markdown), a unit on every number of an
    instance without a clock, no picture unless --picture names one."""
    monkeypatch.chdir(tmp_path)
    code, out, _ = run_cli(capsys, "explain", "--demo", "kyoto", KYOTO_QUESTION)
    assert code == 0 and "**" not in out and "####" not in out and "Details:" in out
    assert "misses Kyoto Geishinkan, though it travels" in out and "->" not in out
    assert list(tmp_path.iterdir()) == []  # nothing written into the current directory
    code, out, _ = run_cli(
        capsys, "explain", "--demo", "kyoto", KYOTO_QUESTION, "--format", "markdown"
    )
    assert code == 0 and "**In short.**" in out and "#### Details" in out
    code, out, _ = run_cli(
        capsys, "explain", "--problem", "tsptw", "--customers", "8", "--seed", "3",
        "--step", "2", "--node", "5",
    )  # fmt: skip
    assert code == 0
    for line in out.splitlines():  # a length or a time without its unit reads as nothing
        if line.startswith(("Travel so far", "Long term")):
            assert re.search(r"\d\.\d{3} units", line), line


def test_explain_json_on_a_generated_instance(capsys):
    """rex explain --json answers the question asked, with the counterfactual's extra length."""
    code, out, _ = run_cli(
        capsys, "explain", "--problem", "cvrp", "--customers", "10", "--seed", "2",
        "--step", "1", "--node", "5", "--json", "--no-picture",
    )  # fmt: skip
    assert code == 0
    report = json.loads(out)
    assert report["question"] == {"vehicle": 0, "step": 1, "alternative": 5}
    assert report["counterfactual_routes"][0][1] == 5
    assert report["comparison"]["extra_length_if_cf"] == pytest.approx(
        report["counterfactual"]["long_term_length"] - report["actual"]["long_term_length"]
    )
    assert report["intention_source"] == "annotator exact" and report["writer"] == "template"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--demo", "kyoto", "Why Temple after Fushimi instead of Kiyomizu?"], "ambiguous"),
        (["--demo", "kyoto"], "ask a question in words, or give --step and --node"),
        (["--problem", "tsptw", "--customers", "6", "--step", "1", "--node", "0"], "step 1"),
        (
            [
                "--problem",
                "tsptw",
                "--customers",
                "8",
                "--seed",
                "1",
                "--route",
                "0,1,2,0",
                "--step",
                "1",
                "--node",
                "3",
            ],
            "cannot explain this route: customers [3, 4, 5, 6, 7, 8] are not visited",
        ),
        (
            [
                "--problem",
                "tsptw",
                "--customers",
                "6",
                "--vehicle",
                "3",
                "--step",
                "1",
                "--node",
                "3",
            ],
            "vehicle 3 does not exist",
        ),
    ],
)
def test_explain_bad_questions_exit_2_with_one_line(capsys, args, message):
    """A question the route cannot take is one line and exit status 2."""
    code, _, err = run_cli(capsys, "explain", *args, "--no-picture")
    assert code == 2 and len(err.strip().splitlines()) == 1 and message in err


def test_app_with_an_impossible_port_exits_2_with_one_line(capsys):
    """rex app refuses a port outside 0..65535 in one line."""
    code, _, err = run_cli(capsys, "app", "--port", "99999")
    assert code == 2 and "--port 99999: expected 0..65535" in err


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("[0, 1.5, 2, 0]", "node ids are integers, got 1.5"),
        ('{"routes": null}', "a solution is a list of routes"),
        ("[0, true, 2, 0]", "node ids are integers, got True"),
        ('[[0, "3", 0]]', "node ids are integers, got '3'"),
    ],
)
def test_a_malformed_solution_file_is_one_line(capsys, tmp_path, content, message):
    """A solution file with a bad node id or shape is one line saying what was expected."""
    path = tmp_path / "solution.json"
    path.write_text(content)
    code, _, err = run_cli(
        capsys,
        "annotate",
        "--problem",
        "tsptw",
        "--customers",
        "5",
        "--seed",
        "1",
        "--solution",
        str(path),
        "--annotator",
        "exact",
    )
    assert code == 2 and message in err and err.count("\n") == 1 and "Traceback" not in err


def test_an_instance_too_large_for_memory_is_refused_up_front(capsys):
    """An instance too large for memory is refused before anything is allocated."""
    code, _, err = run_cli(capsys, "solve", "--problem", "tsptw", "--customers", "100000")
    assert code == 2 and "at most 10000 customers are supported" in err and "GiB" in err


def test_sigterm_stops_the_app_in_one_line_with_status_143():
    """``rex app`` stopped by SIGTERM: one line, exit 143 (as a shell reports the signal)."""
    import signal

    app = subprocess.Popen(
        [sys.executable, "-m", "rex.cli", "app", "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert "rex app on http://127.0.0.1:" in app.stdout.readline()
        app.send_signal(signal.SIGTERM)
        _, err = app.communicate(timeout=60)
    finally:
        app.kill()
    assert app.returncode == 143, err
    assert err.strip() == "rex app: stopped by SIGTERM"


@pytest.mark.parametrize(
    "stop, code, line",
    [("Stopped", 143, "rex app: stopped by SIGTERM"), ("KeyboardInterrupt", 130, "rex app: interrupted (Ctrl-C)")],
)  # fmt: skip
@pytest.mark.parametrize("library_error", [RuntimeError, OSError])
def test_a_stop_that_comes_back_as_a_library_error_is_still_the_stop(
    capsys, monkeypatch, stop, code, line, library_error
):
    """A signal inside ``threading`` (``release unlocked lock``) or a socket call: the stop's line."""
    import rex.explain.cli
    import rex.stopping

    def stopped_inside_the_library(args):
        try:
            raise rex.stopping.Stopped if stop == "Stopped" else KeyboardInterrupt
        except BaseException:
            raise library_error("release unlocked lock")  # noqa: B904 (as the library does)

    monkeypatch.setattr(rex.explain.cli, "run_app", stopped_inside_the_library)
    exit_code, _, err = run_cli(capsys, "app", "--port", "0")
    assert exit_code == code and err.strip() == line


@pytest.mark.mlflow
def test_a_tracking_server_that_is_not_mlflow_or_not_there_fails_in_seconds(tmp_path):
    """``rex report --tracking`` at a plain web server, or at a closed port: one line, exit 2."""
    import socket
    import time

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    web = subprocess.Popen(
        [sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1"],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        for _ in range(100):
            with socket.socket() as probe:
                if probe.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        for uri, message in (
            (f"http://127.0.0.1:{port}", "answers HTTP but not as an MLflow tracking server"),
            ("http://127.0.0.1:9", "does not answer"),
        ):
            done = subprocess.run(
                [sys.executable, "-m", "rex.cli", "report", "--tracking", uri, "--out",
                 str(tmp_path / "report")],
                capture_output=True, text=True, timeout=120,
            )  # fmt: skip
            assert done.returncode == 2 and message in done.stderr, done.stderr
            assert len(done.stderr.strip().splitlines()) == 1
    finally:
        web.kill()


def test_an_answer_that_cannot_be_written_is_one_line_and_status_2():
    """``rex solve > /dev/full``: exit 2 with the reason, no traceback."""
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [sys.executable, "-m", "rex.cli", "solve", "--problem", "tsp", "--customers", "5",
             "--solver", "exact"],
            stdout=full, stderr=subprocess.PIPE, text=True, timeout=120,
        )  # fmt: skip
    assert done.returncode == 2
    assert done.stderr.strip() == "rex: error: cannot write the answer: No space left on device"


def test_an_instance_file_that_cannot_be_written_leaves_nothing_behind(tmp_path):
    """A write that fails (here: a folder, not a file, in the way) leaves no temporary file."""
    from rex.errors import InstanceError
    from rex.problems.io import save_instance

    (tmp_path / "x.json").mkdir()  # os.replace cannot put a file there
    with pytest.raises(InstanceError, match="cannot write"):
        save_instance(generate("tsp", 5, 1), tmp_path / "x.json")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.json"]


def refused(capsys, *args) -> str:
    """The stderr of a command line argparse refuses (exit status 2)."""
    with pytest.raises(SystemExit) as stop:
        main(list(args))
    assert stop.value.code == 2
    return capsys.readouterr().err


def test_an_unquoted_question_is_refused_by_explain_with_the_hint_to_quote_it(capsys):
    """Leftover words: the sub-command's usage and name, and the quoted question to type."""
    err = refused(capsys, "explain", "--demo", "kyoto", "Why", "Ginkaku-ji", "after")
    assert err.startswith("usage: rex explain")
    assert (
        "rex explain: error: unrecognized arguments: Ginkaku-ji after "
        '(put the question in quotes: "Why Ginkaku-ji after")'
    ) in err
    err = refused(capsys, "explain", "--demo", "kyoto", "Why?", "--alternative", "x")
    assert "rex explain: error: unrecognized arguments: --alternative x" in err
    assert "quotes" not in err


def test_a_route_ortools_cannot_find_is_made_by_pyvrp_unless_a_solver_was_chosen(capsys):
    """No --solver: where OR-Tools finds no feasible TSPTW-50 route, PyVRP makes it, said once."""
    from argparse import Namespace

    from rex.cli_args import routes_from_args
    from rex.errors import SolveError

    instance = generate("tsptw", 50, 1)  # OR-Tools' 100 solutions miss its windows
    asked = Namespace(route=None, solution=None, solver="ortools")
    with pytest.raises(SolveError, match="no feasible completion"):
        routes_from_args(asked, instance)
    routes = routes_from_args(Namespace(route=None, solution=None, solver=None), instance)
    assert instance.evaluate(routes).feasible
    (note,) = capsys.readouterr().err.strip().splitlines()
    assert "solved with pyvrp instead (--solver chooses)" in note


@pytest.mark.parametrize(
    ("given", "message"),
    [
        ("tsptw99", "no shipped classifier 'tsptw99/ec_ce'"),
        ("missing.pt", "--classifier missing.pt: no such file"),
    ],
)
def test_a_classifier_that_is_not_there_is_refused_before_torch_is_imported(given, message):
    """An unknown shipped name or a missing file is one line, before torch's import is paid."""
    code, torch_loaded, stderr = run_watching_torch(
        "from rex.cli import main\n"
        f"code = main(['explain', '--demo', 'kyoto', '--classifier', {given!r}, "
        "'--step', '1', '--node', '3', '--no-picture'])"
    )
    assert (code, torch_loaded) == (2, False), stderr
    assert message in stderr and len(stderr.strip().splitlines()) == 1
