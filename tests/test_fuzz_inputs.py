"""Property-based tests: every reader of user input answers malformed input with a RexError.

Each property starts from a valid input, damages it the ways users and attackers do
(a line dropped, a token replaced, the text cut short, a field of another type) and
requires one of two outcomes: a valid object, or a :class:`~rex.errors.RexError` whose
message is one line (what the command line prints before exit 2). Any other exception
is a traceback a user would see, and fails.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from rex.errors import RexError
from rex.explain.kyoto import kyoto_tour, read_tour
from rex.explain.questions import parse_question
from rex.problems import generate
from rex.problems.base import parse_route_text
from rex.problems.io import load_instance, save_instance
from rex.problems.standard_files import read_solution, read_standard, write_standard
from tests.fuzzing import fuzz_settings

FUZZ = fuzz_settings(60)
DATA = Path(__file__).resolve().parents[1] / "rex" / "explain" / "data" / "kyoto"

# what users put where a number or a name belongs
JUNK = st.one_of(
    st.sampled_from(["", "-1", "0", "2.5", "1e309", "nan", "inf", "abc", "９", "１２:００", "-0"]),
    st.text(max_size=12),
    st.integers(-(10**20), 10**20).map(str),
)


def one_line_or_valid(read) -> object | None:
    """``read()``'s result, or None after a one-line RexError; any other exception fails."""
    try:
        return read()
    except RexError as exc:
        message = str(exc)
        assert message and "\n" not in message.strip(), f"not one line: {message!r}"
        assert "Traceback" not in message
        return None


@st.composite
def damaged(draw, text: str) -> str:
    """``text`` with one damage: a line dropped or doubled, a token replaced, a cut."""
    lines = text.splitlines()
    kind = draw(st.sampled_from(["drop", "double", "token", "cut", "blank"]))
    k = draw(st.integers(0, len(lines) - 1))
    if kind == "drop":
        lines.pop(k)
    elif kind == "double":
        lines.insert(k, lines[k])
    elif kind == "blank":
        lines.insert(k, "")
    elif kind == "token":
        tokens = lines[k].replace(",", " , ").split() or [""]
        t = draw(st.integers(0, len(tokens) - 1))
        tokens[t] = draw(JUNK)
        lines[k] = " ".join(tokens).replace(" , ", ",")
    else:
        joined = "\n".join(lines)
        return joined[: draw(st.integers(0, len(joined)))]
    return "\n".join(lines) + "\n"


def write(name: str, text: str) -> Path:
    folder = Path(tempfile.mkdtemp(prefix="rex-fuzz-"))
    path = folder / name
    path.write_text(text, "utf-8")
    return path


def standard_text(problem: str, suffix: str) -> str:
    instance = generate(problem, 6, seed=3)
    path = Path(tempfile.mkdtemp(prefix="rex-fuzz-")) / f"valid{suffix}"
    write_standard(instance, path, scale=1000)
    return path.read_text()


VRP_TEXT = standard_text("cvrp", ".vrp")
TSP_TEXT = standard_text("tsp", ".tsp")


@FUZZ
@given(st.data())
def test_vrplib_and_tsplib_files(data):
    """A damaged .vrp or .tsp file: a valid instance or one line naming the section."""
    text, suffix = data.draw(st.sampled_from([(VRP_TEXT, ".vrp"), (TSP_TEXT, ".tsp")]))
    path = write(f"instance{suffix}", data.draw(damaged(text)))
    instance = one_line_or_valid(lambda: read_standard(path))
    if instance is not None:  # what is read is a whole instance, never a half-read one
        assert instance.travel_time.shape == (instance.num_nodes, instance.num_nodes)
        assert np.all(np.isfinite(instance.travel_time))


@FUZZ
@given(st.lists(st.text(alphabet="Route #:0123456789 -,x\t", max_size=30), max_size=6))
def test_vrplib_solution_files(lines):
    """A .sol file of arbitrary lines: checked routes or one line."""
    instance = generate("cvrp", 6, seed=3)
    path = write("routes.sol", "\n".join(lines) + "\n")
    routes = one_line_or_valid(lambda: read_solution(path, instance))
    if routes is not None:
        assert sorted(v for r in routes for v in r[1:-1]) == list(range(1, 7))


TOUR_TEXT = (DATA / "destinations.csv").read_text("utf-8")
MATRIX_TEXT = (DATA / "travel_time_matrix.csv").read_text("utf-8")


@FUZZ
@given(st.data())
def test_tour_and_travel_time_csvs(data):
    """Damaged destination or travel-time tables: a tour or one line."""
    which = data.draw(st.sampled_from(["destinations", "matrix"]))
    tour_text = data.draw(damaged(TOUR_TEXT)) if which == "destinations" else TOUR_TEXT
    matrix_text = data.draw(damaged(MATRIX_TEXT)) if which == "matrix" else MATRIX_TEXT
    tour = one_line_or_valid(
        lambda: read_tour(write("stops.csv", tour_text), write("times.csv", matrix_text))
    )
    if tour is not None:
        assert len(set(tour.names)) == tour.instance.num_nodes  # distinct names, one per stop
        assert np.all(tour.instance.windows[:, 0] <= tour.instance.windows[:, 1])


JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-5, 50)
    | st.floats(allow_nan=True)
    | st.text(max_size=5),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=12,
)


@FUZZ
@given(st.data())
def test_json_instances(data):
    """A rex JSON instance with one field replaced by any JSON value: an instance or one line."""
    problem = data.draw(st.sampled_from(["tsptw", "pctsp", "pctsptw", "cvrp"]))
    folder = Path(tempfile.mkdtemp(prefix="rex-fuzz-"))
    path = save_instance(generate(problem, 5, seed=1), folder / "instance.json")
    fields = json.loads(path.read_text())
    key = data.draw(st.sampled_from(sorted(fields)))
    fields[key] = data.draw(JSON_VALUES)
    path.write_text(json.dumps(fields))
    instance = one_line_or_valid(lambda: load_instance(path))
    if instance is not None:  # and it survives its own round trip
        assert type(instance).from_dict(instance.to_dict()).same_as(instance)


@FUZZ
@given(st.text(alphabet="0123456789,-. x", max_size=30))
def test_command_line_routes(text):
    """``--route`` text: a checked route or one line (never a permutation error traceback)."""
    instance = generate("tsptw", 5, seed=2)
    route = one_line_or_valid(lambda: instance.check_routes([parse_route_text(text)]))
    if route is not None:  # a structurally valid route; evaluate names what it leaves out
        customers = route[0][1:-1]
        assert route[0][0] == route[0][-1] == 0
        assert len(set(customers)) == len(customers) and set(customers) <= {1, 2, 3, 4, 5}
        evaluation = instance.evaluate(route)
        if len(customers) < 5:  # '0,0' and friends: infeasible, naming the unvisited
            assert not evaluation.feasible and evaluation.violation.constraint == "coverage"


KYOTO = kyoto_tour()
QUESTION_WORDS = st.sampled_from(
    ["Why", "why not", "after", "instead of", "and not", "?", ",", "first", "next", *KYOTO.names]
)


@FUZZ
@given(st.lists(QUESTION_WORDS | st.text(max_size=8), max_size=9))
def test_questions(words):
    """Any word salad of question words and names: a question about the route or one line."""
    route = [*range(KYOTO.instance.num_nodes), 0]
    question = one_line_or_valid(lambda: parse_question(" ".join(words), route, KYOTO.names))
    if question is not None:
        assert 1 <= question.step < len(route) and question.alternative != route[question.step]
