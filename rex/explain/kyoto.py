"""The Kyoto tourist route of the paper's demo, as a TSPTW instance with a travel-time matrix.

Data (``data/kyoto/``): nine destinations with opening hours, stay durations
and remarks, and a driving-time matrix in seconds (row = origin). Times in
the instance are seconds after the start at Kyoto Station (07:00); windows
open-closed on arrival, the stay is the node's service time.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from importlib import resources

import numpy as np

from rex.errors import RexError
from rex.problems.tsptw import TSPTWInstance


@dataclass(frozen=True)
class Tour:
    """A tour instance with what a person reads: names, remarks, the clock of time 0."""

    instance: TSPTWInstance
    names: tuple[str, ...]
    remarks: tuple[str, ...]
    start_clock: int  # seconds after midnight at time 0

    def clock(self, seconds: float) -> str:
        """``seconds`` after the start as ``hh:mm``."""
        total = int(self.start_clock + seconds) // 60  # floor, as a clock shows it
        return f"{total // 60:02d}:{total % 60:02d}"


_CLOCK = re.compile(
    r"^\s*([0-9]{1,2}):([0-9]{2})\s*$"
)  # ASCII digits only: "０９:００" is no clock time


def clock_seconds(clock: str) -> int:
    """Seconds after midnight of ``"hh:mm"`` (00:00 to 24:00).

    Raises
    ------
    RexError
        For anything else (``"4pm"``, ``"25:99"``, ``"-3:-70"``), quoting it.
    """
    match = _CLOCK.match(str(clock))
    hours, minutes = (int(match.group(1)), int(match.group(2))) if match else (-1, -1)
    if not match or minutes > 59 or hours > 24 or (hours == 24 and minutes):
        raise RexError(f"time {str(clock)!r} is not a clock time; expected HH:MM, e.g. 09:30")
    return hours * 3600 + minutes * 60


TOUR_COLUMNS = ("name", "lat", "lng", "open", "close", "stay_hours")


def _read(name: str) -> list[list[str]]:
    text = resources.files("rex.explain").joinpath("data", "kyoto", name).read_text("utf-8")
    return list(csv.reader(text.splitlines()))


def _read_file(path) -> list[list[str]]:
    from pathlib import Path

    try:
        return list(csv.reader(Path(path).read_text("utf-8").splitlines()))
    except (OSError, UnicodeDecodeError) as exc:
        raise RexError(f"cannot read {str(path)!r}: {exc}") from None


def tour_from_tables(
    destinations: list[list[str]], matrix: list[list[str]], what: str = "tour"
) -> Tour:
    """A :class:`Tour` from its two CSV tables (header rows included).

    ``destinations``: one row per stop, the start first, columns ``name, lat, lng, open,
    close, stay_hours`` (times ``HH:MM``; ``remarks`` optional). ``matrix``: a header row
    ``origin, <name>, ...`` and one row per origin, travel times in seconds, in the same
    order as the destinations (any matrix: asymmetric, triangle inequality not needed).
    """
    # blank lines (a file's trailing newline, a spacer) are not rows
    destinations = [r for r in destinations if any(cell.strip() for cell in r)]
    matrix = [r for r in matrix if any(cell.strip() for cell in r)]
    if not destinations or not matrix:
        raise RexError(f"{what}: a destinations table and a travel-time table are needed")
    header, *rows = destinations
    column = {name.strip(): i for i, name in enumerate(header)}
    missing = [c for c in TOUR_COLUMNS if c not in column]
    if missing:
        raise RexError(
            f"{what}: destinations lack columns {missing}; expected {list(TOUR_COLUMNS)}"
        )
    if len(rows) < 2:
        raise RexError(f"{what}: needs the start and at least one destination")
    short = [i for i, r in enumerate(rows, start=2) if len(r) < len(header) - ("remarks" in column)]
    if short:
        raise RexError(
            f"{what}: destinations row {short[0]} has fewer fields than the header "
            f"({', '.join(h.strip() for h in header)})"
        )
    names = tuple(r[column["name"]].strip() for r in rows)
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise RexError(
            f"{what}: two stops are named {repeated[0]!r}; every stop needs its own name"
        )
    start = clock_seconds(rows[0][column["open"]])
    try:
        windows = np.array(
            [
                [
                    max(0, clock_seconds(r[column["open"]]) - start),
                    clock_seconds(r[column["close"]]) - start,
                ]
                for r in rows
            ],
            dtype=np.float64,
        )
        stay = np.array([float(r[column["stay_hours"]]) * 3600 for r in rows])
        coords = np.array([[float(r[column["lng"]]), float(r[column["lat"]])] for r in rows])
    except (ValueError, IndexError) as exc:
        raise RexError(f"{what}: a destinations row is malformed: {exc}") from None
    for name, r in zip(names, rows, strict=True):
        if clock_seconds(r[column["close"]]) < clock_seconds(r[column["open"]]):
            raise RexError(
                f"{what}: {name} closes at {r[column['close']].strip()}, before it opens at "
                f"{r[column['open']].strip()}"
            )
    matrix_header, *matrix_rows = matrix
    if (
        tuple(h.strip() for h in matrix_header[1:]) != names
        or tuple(r[0].strip() for r in matrix_rows) != names
    ):
        raise RexError(
            f"{what}: the travel-time table's rows and columns must name the destinations in "
            f"their order ({', '.join(names)})"
        )
    ragged = [r[0].strip() for r in matrix_rows if len(r) != len(names) + 1]
    if ragged:
        raise RexError(
            f"{what}: the travel-time row of {ragged[0]} has "
            f"{len(matrix_rows[names.index(ragged[0])]) - 1} times; expected {len(names)}, one per stop"
        )
    try:
        times = np.array([[float(v) for v in r[1:]] for r in matrix_rows])
    except ValueError as exc:
        raise RexError(f"{what}: a travel time is not a number: {exc}") from None
    instance = TSPTWInstance(coords=coords, travel_time=times, windows=windows, service_time=stay)
    remarks = tuple(
        r[column["remarks"]].strip() if "remarks" in column and len(r) > column["remarks"] else ""
        for r in rows
    )
    return Tour(instance, names, remarks, start)


def read_tour(destinations, travel_time) -> Tour:
    """A tour from two CSV files (see :func:`tour_from_tables` for their columns)."""
    return tour_from_tables(_read_file(destinations), _read_file(travel_time), str(destinations))


def kyoto_tour() -> Tour:
    """The Kyoto tour: Kyoto Station (node 0) and eight destinations."""
    return tour_from_tables(
        _read("destinations.csv"), _read("travel_time_matrix.csv"), "Kyoto tour"
    )
