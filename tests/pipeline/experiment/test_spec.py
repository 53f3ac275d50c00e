"""The experiment file: what it declares becomes steps, checked before anything runs."""

from __future__ import annotations

from pathlib import Path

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
    ship = next(s for s in n20.ships if s.training.key == "tsptw20/ec_scbce")
    state = ship_state(ship, set())
    assert state["state"] == "waiting"
    assert "retrain=[tsptw20/ec_scbce]" in state["reason"]


def test_a_committed_model_of_its_rows_committed_run_is_shipped(n20):
    """models/tsptw20/ec_ce holds the weights of the run its row's record names: done."""
    ship = next(s for s in n20.ships if s.training.key == "tsptw20/ec_ce")
    assert ship_state(ship, set()) == {"state": "done", "out": "models/tsptw20/ec_ce"}


@pytest.mark.parametrize(
    "path",
    sorted(str(p) for p in Path("configs/experiments").glob("*.yaml")),
    ids=lambda p: Path(p).stem,
)
def test_every_shipped_experiment_file_loads_with_its_datasets_and_trainings_checked(path):
    """Each file in configs/experiments plans at least one table, every training on a dataset."""
    plan = load_experiment(path, ["tracking.uri=off"])
    assert plan.tables
    names = {d.name for d in plan.datasets}
    assert all(t.data in {str(d.config.output) for d in plan.datasets} for t in plan.trainings)
    assert all(t.dataset.name in names for t in plan.tables)


def test_each_bf16_pair_differs_from_its_fp32_twin_in_precision_alone():
    """bf16-pairs.yaml: same seed, data and recipe on both sides of a pair; only precision moves."""
    plan = load_experiment("configs/experiments/bf16-pairs.yaml", ["tracking.uri=off"])
    by_variant = {t.variant: t.config for t in plan.trainings}
    seeds = set()
    for variant, fp32 in by_variant.items():
        if "+bf16" in variant:
            continue
        bf16 = by_variant[variant.replace("+seed", "+bf16+seed")]
        assert (fp32.trainer.precision, bf16.trainer.precision) == ("32-true", "bf16-mixed")
        assert fp32.seed == bf16.seed and fp32.data == bf16.data and fp32.loss == bf16.loss
        assert fp32.model == bf16.model and fp32.optim == bf16.optim
        seeds.add(fp32.seed)
    assert len(seeds) == 2 and 1234 not in seeds  # new seeds beside the committed pair's
