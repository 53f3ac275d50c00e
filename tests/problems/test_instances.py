"""Instances validate on construction and round-trip losslessly."""

from __future__ import annotations

import numpy as np
import pytest

from rex.errors import InstanceError, RouteError
from rex.problems import (
    CVRPInstance,
    PCTSPInstance,
    TSPInstance,
    TSPTWInstance,
    generate,
    instance_from_dict,
)
from rex.problems.io import load_instance, save_instance
from tests.conftest import PROBLEM_NAMES

SQUARE = [[0, 0], [0, 1], [1, 1], [1, 0]]


@pytest.mark.parametrize("problem", PROBLEM_NAMES)
def test_dict_round_trip_is_bit_exact(problem):
    """An instance's dict gives back the same instance, array bytes included."""
    inst = generate(problem, 20, 3)
    back = instance_from_dict(inst.to_dict())
    assert back.same_as(inst)
    for key, value in inst.to_dict().items():
        if key != "problem":
            assert value.tobytes() == back.to_dict()[key].tobytes()


@pytest.mark.parametrize("problem", PROBLEM_NAMES)
@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_file_round_trip_is_bit_exact(tmp_path, problem, suffix):
    """An instance saved as JSON or npz loads back the same, written atomically."""
    inst = generate(problem, 13, 5)
    path = save_instance(inst, tmp_path / f"inst{suffix}")
    assert load_instance(path).same_as(inst)
    assert not list(tmp_path.glob(".*tmp"))  # the temporary file was renamed


def test_matrix_instance_round_trips(tmp_path):
    """An instance given by an asymmetric matrix and service times saves and loads."""
    matrix = np.array([[0, 5, 7], [6, 0, 3], [8, 2, 0]], dtype=float)
    inst = TSPTWInstance(
        travel_time=matrix, windows=[[0, 100], [0, 50], [10, 60]], service_time=[0, 4, 2]
    )
    assert inst.coords is None and not inst.symmetric
    assert load_instance(save_instance(inst, tmp_path / "m.json")).same_as(inst)


def test_unreadable_files_are_errors(tmp_path):
    """Unreadable, missing or wrongly named instance files are errors saying which."""
    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "bad.npz").write_bytes(b"garbage")
    for name in ("bad.json", "bad.npz"):
        with pytest.raises(InstanceError, match="cannot read instance file"):
            load_instance(tmp_path / name)
    with pytest.raises(InstanceError, match="does not exist"):
        load_instance(tmp_path / "missing.json")
    with pytest.raises(InstanceError, match=r"must end in \.json, \.npz, \.vrp or \.tsp"):
        save_instance(generate("tsp", 3, 0), tmp_path / "x.txt")


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (
            lambda: TSPInstance(coords=[[0, 0], [np.nan, 1]]),
            r"coords has a non-finite value at index \(1, 0\)",
        ),
        (lambda: TSPInstance(coords=[[0, 0, 0], [1, 1, 1]]), r"coords must have shape \(any, 2\)"),
        (lambda: TSPInstance(coords=[[0, 0]]), "at least one customer"),
        (lambda: TSPInstance(), "needs coords or a travel_time matrix"),
        (lambda: TSPInstance(travel_time=[[0, 1], [-1, 0]]), "travel_time must be >= 0"),
        (
            lambda: TSPTWInstance(coords=SQUARE, windows=[[0, 9]] * 3),
            r"windows must have shape \(4, 2\)",
        ),
        (
            lambda: TSPTWInstance(coords=SQUARE, windows=[[0, 9], [5, 4], [0, 9], [0, 9]]),
            r"windows\[1\] = \[5, 4\] opens after it closes",
        ),
        (
            lambda: TSPTWInstance(coords=SQUARE, windows=[[0, 9]] * 4, service_time=[0, -1, 0, 0]),
            "service_time must be >= 0",
        ),
        (
            lambda: CVRPInstance(coords=SQUARE, demands=[0, 5, 9, 2], capacity=8),
            "capacity 8 is below the demand 9 of customer 2",
        ),
        (
            lambda: CVRPInstance(coords=SQUARE, demands=[1, 5, 2, 2], capacity=8),
            "depot's demand must be 0",
        ),
        (
            lambda: CVRPInstance(coords=SQUARE, demands=[0, 1.5, 2, 2], capacity=8),
            "demands must hold integers",
        ),
        (
            lambda: CVRPInstance(coords=SQUARE, demands=[0, 1, 2, 2], capacity=2**64),
            "capacity must fit a 64-bit integer, got 18446744073709551616",
        ),
        (
            lambda: PCTSPInstance(
                coords=SQUARE, prizes=[0, -1, 1, 1], penalties=[0] * 4, min_prize=0.5
            ),
            "prizes must be >= 0",
        ),
        (
            lambda: PCTSPInstance(
                coords=SQUARE, prizes=[0, 0.1, 0.1, 0.1], penalties=[0] * 4, min_prize=0.5
            ),
            "min_prize 0.5 exceeds the total customer prize 0.3",
        ),
    ],
)
def test_validation_names_the_bad_value(build, message):
    """An instance field of a wrong shape or value is refused naming the field and the value."""
    with pytest.raises(InstanceError, match=message):
        build()


def test_from_dict_rejects_unknown_keys_and_wrong_problem():
    """from_dict refuses unknown keys and another problem's instance."""
    data = generate("cvrp", 4, 0).to_dict()
    with pytest.raises(InstanceError, match=r"unknown cvrp instance keys \['colour'\]"):
        instance_from_dict({**data, "colour": 1})
    with pytest.raises(InstanceError, match="is a 'cvrp' instance, not 'tsp'"):
        TSPInstance.from_dict(data)


def test_arrays_are_read_only_copies():
    """An instance copies its arrays and keeps them read-only."""
    coords = np.array(SQUARE, dtype=float)
    inst = TSPInstance(coords=coords)
    coords[0, 0] = 9.0
    assert inst.coords[0, 0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        inst.coords[0, 0] = 1.0


def test_subset_renumbers_nodes_and_keeps_fields():
    """subset renumbers the nodes it keeps, with their fields, and must start at the depot."""
    inst = generate("pctsptw", 10, 1)
    sub = inst.subset([0, 3, 7])
    assert sub.num_nodes == 3
    assert np.array_equal(sub.coords, inst.coords[[0, 3, 7]])
    assert np.array_equal(sub.windows, inst.windows[[0, 3, 7]])
    assert sub.min_prize == pytest.approx(min(inst.min_prize, inst.prizes[[3, 7]].sum()))
    with pytest.raises(RouteError, match="must start with the depot"):
        inst.subset([3, 0])
