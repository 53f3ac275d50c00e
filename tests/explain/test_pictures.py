"""Pictures: both routes side by side as PNG and SVG; a matrix-only instance is refused."""

from __future__ import annotations

import numpy as np
import pytest

from rex.counterfactual import WhyNotQuestion
from rex.explain.explanation import explain
from rex.explain.pictures import draw_explanation
from rex.problems import generate
from rex.problems.tsptw import TSPTWInstance


@pytest.fixture(scope="module")
def explained():
    instance = generate("cvrp", 10, 2)
    from rex.solvers import OrToolsSolver

    solver = OrToolsSolver(time_limit=None, solution_limit=50)
    routes = solver.solve(instance).routes
    return explain(instance, routes, WhyNotQuestion(0, 1, routes[1][1]), solver=solver)


def test_png_and_svg_are_written(explained, tmp_path):
    """An explanation draws to PNG and to SVG."""
    png = draw_explanation(explained, tmp_path / "e.png")
    svg = draw_explanation(explained, tmp_path / "e.svg")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text and "counterfactual edge" in text


def test_unknown_format_and_matrix_instances_are_refused(explained, tmp_path):
    """Other image formats and instances without coordinates are refused."""
    with pytest.raises(ValueError, match=r"\.png or \.svg"):
        draw_explanation(explained, tmp_path / "e.jpg")
    matrix = TSPTWInstance(travel_time=np.ones((3, 3)) - np.eye(3), windows=np.array([[0, 9]] * 3))
    from dataclasses import replace

    with pytest.raises(ValueError, match="no coordinates"):
        draw_explanation(replace(explained, instance=matrix), tmp_path / "m.png")


def test_a_tour_picture_has_node_ids_travel_in_the_text_s_units_and_labelled_axes(tmp_path):
    """The ids the text speaks of, the travel as the text gives it, longitude and latitude."""
    from rex.explain.kyoto import kyoto_tour
    from rex.explain.text import Units
    from rex.solvers import OrToolsSolver

    tour = kyoto_tour()
    solver = OrToolsSolver(time_limit=None, solution_limit=100)
    routes = solver.solve(tour.instance).routes
    e = explain(tour.instance, routes, WhyNotQuestion(0, 2, routes[0][3]), solver=solver,
                names=tour.names)  # fmt: skip
    units = Units(tour.clock, tour.remarks)
    text = draw_explanation(e, tmp_path / "kyoto.svg", units).read_text()
    assert f"actual: {units.duration(e.actual.long_term_length)} of travel" in text
    assert "6 Kyoto Geishinkan" in text and "longitude (°)" in text and "latitude (°)" in text
