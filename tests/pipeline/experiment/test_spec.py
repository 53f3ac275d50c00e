"""The experiment file: what it declares becomes steps, checked before anything runs."""

from __future__ import annotations

import pytest

from pipeline.dataset.config import ConfigError
from pipeline.experiment.spec import load_experiment
from pipeline.experiment.status import ship_state

N20 = "configs/experiments/table1-n20.yaml"


@pytest.fixture(scope="module")
def n20():
    """The N = 20 experiment as shipped (its rows stand on committed records)."""
    return load_experiment(N20, ["tracking.uri=off"])


def _training(plan, key):
    return next(t for t in plan.trainings if t.key == key)


def test_retrain_trains_a_row_again_though_its_committed_record_stands(n20):
    """``retrain=[tsptw20/ec_ce]``: that row is unfinished (trained again), the others keep
    their committed records."""
    plan = load_experiment(N20, ["retrain=[tsptw20/ec_ce]", "tracking.uri=off"])
    again, kept = _training(plan, "tsptw20/ec_ce"), _training(plan, "tsptw20/ec_scbce")
    assert again.finished_dir() is None
    assert kept.finished_dir() is not None and kept.finished_dir().name == "ec_scbce"
    assert _training(n20, "tsptw20/ec_ce").finished_dir() is not None


def test_retrain_of_a_training_the_experiment_does_not_have_is_refused():
    """An unknown ``<table>/<variant>`` in ``retrain`` is one error naming it."""
    with pytest.raises(ConfigError, match=r"retrain names 'tsptw20/ec_zz', not one of"):
        load_experiment(N20, ["retrain=[tsptw20/ec_zz]"])


def test_a_record_without_weights_waits_to_ship_and_says_how_to_retrain(n20):
    """A shipped row whose committed record keeps no weights names the retrain override."""
    ship = next(s for s in n20.ships if s.training.key == "tsptw20/ec_ce")
    state = ship_state(ship, set())
    assert state["state"] == "waiting"
    assert "retrain=[tsptw20/ec_ce]" in state["reason"]
