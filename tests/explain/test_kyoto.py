"""The Kyoto tour: the paper's route and question, answered from the data."""

from __future__ import annotations

import json

import pytest

from rex.counterfactual import QuestionError, WhyNotQuestion
from rex.explain.explanation import explain
from rex.explain.kyoto import kyoto_tour
from rex.explain.text import Units, template_text
from rex.solvers import OrToolsSolver

SOLVER = OrToolsSolver(time_limit=None, solution_limit=200)


@pytest.fixture(scope="module")
def tour():
    return kyoto_tour()


@pytest.fixture(scope="module")
def answer(tour):
    actual = SOLVER.solve(tour.instance)
    question = WhyNotQuestion(0, 2, tour.names.index("Kiyomizu-dera Temple"))
    return explain(tour.instance, actual, question, solver=SOLVER, names=tour.names)


def test_the_tour_instance_follows_the_data(tour):
    """Nine nodes, windows relative to 07:00, stays as service time, asymmetric matrix."""
    i = tour.instance
    assert i.num_nodes == 9 and tour.names[0] == "Kyoto Station"
    geishinkan = tour.names.index("Kyoto Geishinkan")
    assert tuple(i.windows[geishinkan]) == (3.5 * 3600, 4.5 * 3600)
    assert i.service_time[geishinkan] == 2.5 * 3600
    assert tour.clock(i.windows[geishinkan][1]) == "11:30"
    assert not i.symmetric


def test_actual_route_is_the_reference_itinerary(tour, answer):
    """Station, Fushimi, Ginkaku-ji, Geishinkan, ... 7,934 s of travel, back 20:12 (the reference code's demo)."""
    names = [tour.names[v] for v in answer.actual_routes[0]]
    assert names[:4] == [
        "Kyoto Station",
        "Fushimi Inari-taisha Shrine",
        "Ginkaku-ji Temple",
        "Kyoto Geishinkan",
    ]
    assert answer.actual.long_term_length == 7934
    assert tour.clock(answer.actual.return_time) == "20:12"


def test_counterfactual_misses_the_geishinkan_tour(tour, answer):
    """Kiyomizu-dera first: the English-guided tour at Kyoto Geishinkan is out of reach."""
    geishinkan = tour.names.index("Kyoto Geishinkan")
    assert answer.comparison.newly_missed_if_cf == (geishinkan,)
    assert answer.cf.long_term_length == 6931
    assert answer.comparison.extra_length_if_cf == 6931 - 7934
    assert answer.cf.feasibility_ratio == pytest.approx(6 / 7)
    text = template_text(answer, Units(tour.clock, tour.remarks))
    # names, window and remark come from the data files, not from this test
    assert "can no longer reach Kyoto Geishinkan within its window 10:30-11:30" in text
    assert "English guided tour" in text


def test_an_impossible_alternative_is_a_clear_error(tour, answer):
    """Going back to Fushimi (already visited) at step 3 is not a question one can ask."""
    fushimi = tour.names.index("Fushimi Inari-taisha Shrine")
    with pytest.raises(QuestionError):
        explain(tour.instance, answer.actual_routes, WhyNotQuestion(0, 3, fushimi), solver=SOLVER)


def write_tour(tmp_path, matrix_rows=None):
    """A four-stop tour whose road times break the triangle inequality (A -> C direct is slow)."""
    (tmp_path / "stops.csv").write_text(
        "name,lat,lng,open,close,stay_hours,remarks\n"
        "Depot,35.00,135.70,08:00,20:00,0,start\nA,35.01,135.71,08:00,12:00,0.5,\n"
        "B,35.02,135.72,08:00,12:00,0.5,\nC,35.03,135.73,09:00,09:50,0.25,lunch\n"
    )
    rows = matrix_rows or [
        "Depot,0,600,900,7200",
        "A,600,0,300,4500",
        "B,900,300,0,300",
        "C,7200,3600,300,0",
    ]
    (tmp_path / "times.csv").write_text("origin,Depot,A,B,C\n" + "\n".join(rows) + "\n")
    return tmp_path / "stops.csv", tmp_path / "times.csv"


def test_a_tour_of_your_own_from_csv_files(tmp_path, capsys):
    """A tour of one's own from two CSV files loads with its times and is explained."""
    from rex.cli import main
    from rex.explain.kyoto import read_tour

    stops, times = write_tour(tmp_path)
    tour = read_tour(stops, times)
    assert tour.names == ("Depot", "A", "B", "C") and tour.clock(0) == "08:00"
    assert tour.instance.service_time[1] == 1800 and tour.instance.distances[0, 3] == 7200
    # C closes at 09:50: never in time directly (2 h), in time through A and B (09:20)
    code = main(["explain", "--tour", str(stops), "--travel-time", str(times), "--step", "1",
                 "--node", "1", "--json", "--no-picture"])  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 0, err
    (route,) = json.loads(out)["actual_routes"]
    assert sorted(route[1:-1]) == [1, 2, 3] and route[route.index(3) - 1] != 0  # via a stop


def test_malformed_tour_tables_are_one_line(tmp_path, capsys):
    """A tour table with a cell that is not a number is one error line."""
    from rex.cli import main

    stops, times = write_tour(tmp_path, ["Depot,0,1,2,3", "A,1,0,x,3", "B,1,1,0,3", "C,1,1,1,0"])
    code = main(["explain", "--tour", str(stops), "--travel-time", str(times), "--step", "1",
                 "--node", "2", "--no-picture"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "not a number" in err and err.count("\n") == 1


def _kyoto_tables():
    from importlib import resources

    folder = resources.files("rex.explain").joinpath("data", "kyoto")
    return (
        folder.joinpath("destinations.csv").read_text("utf-8"),
        folder.joinpath("travel_time_matrix.csv").read_text("utf-8"),
    )


def _write(tmp_path, destinations, matrix):
    (tmp_path / "d.csv").write_text(destinations)
    (tmp_path / "m.csv").write_text(matrix)
    return tmp_path / "d.csv", tmp_path / "m.csv"


def test_a_tour_csv_with_blank_lines_reads_as_without(tmp_path):
    """Trailing and spacer blank lines are not rows."""
    from rex.explain.kyoto import kyoto_tour, read_tour

    destinations, matrix = _kyoto_tables()
    tour = read_tour(
        *_write(tmp_path, destinations + "\n\n", matrix.replace("\n", "\n\n", 1) + "\n")
    )
    assert tour.names == kyoto_tour().names


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("duplicate", "two stops are named"),
        ("ragged", "has 7 times; expected 9, one per stop"),
        ("closes_early", "closes at 08:00, before it opens at"),
    ],
)
def test_a_malformed_tour_is_one_error_naming_the_stop(tmp_path, edit, message):
    """Repeated names, a ragged travel-time row, a window closing before it opens: refused."""
    from rex.errors import RexError
    from rex.explain.kyoto import read_tour

    destinations, matrix = _kyoto_tables()
    rows = destinations.splitlines()
    if edit == "duplicate":
        second = rows[2].split(",")[0]
        destinations = destinations.replace(rows[3].split(",")[0] + ",", second + ",", 1)
        matrix = matrix.replace(rows[3].split(",")[0], second)
    elif edit == "ragged":
        lines = matrix.splitlines()
        lines[2] = ",".join(lines[2].split(",")[:-2])
        matrix = "\n".join(lines) + "\n"
    else:
        header = rows[0].split(",")
        cells = rows[2].split(",")
        cells[header.index("close")] = "08:00"
        rows[2] = ",".join(cells)
        destinations = "\n".join(rows) + "\n"
    with pytest.raises(RexError, match=message):
        read_tour(*_write(tmp_path, destinations, matrix))


def test_full_width_digits_are_not_a_clock_time():
    """``０９:００`` (full-width digits) is refused like any other non-HH:MM text."""
    from rex.errors import RexError
    from rex.explain.kyoto import clock_seconds

    assert clock_seconds("09:00") == 9 * 3600
    with pytest.raises(RexError, match="is not a clock time"):
        clock_seconds("\uff10\uff19:\uff10\uff10")
