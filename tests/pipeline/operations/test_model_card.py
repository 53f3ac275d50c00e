"""Model cards: made from model.json alone, saying what the record holds and nothing else."""

from __future__ import annotations

import json
from dataclasses import asdict, replace
from pathlib import Path

import pytest

pytest.importorskip("torch")

from pipeline.operations.model_card import model_card, training_summary
from pipeline.operations.shipped import MODEL_JSON
from pipeline.operations.shipping import ShippedModel
from rex.model.shipped import shipped_dir, shipped_names
from tests.pipeline.table1.test_fit import HISTORY, run_dir


def record(**changes) -> ShippedModel:
    """A CVRP-20 EC_scbce on the reference kept rule, trained on 32K of 128K instances."""
    dataset = {
        "problem": "cvrp", "customers": 20, "seed": 7,
        "splits": {"train": 128000, "val": 10000, "test": 10000, "cf": 10000},
        "route_solver": {"name": "pyvrp", "options": {"iterations": 100}},
        "annotator": "lkh", "annotator_options": {}, "cvrp_kept": "fits",
        "audit": {"annotator": "exact"},
    }  # fmt: skip
    recipe = {
        "seed": 3,
        "model": {"node_encoder": "transformer", "decoder": "transformer", "hidden": 128,
                  "heads": 8, "layers": 2, "dropout": 0.1, "decoder_causal": True,
                  "positional_encoding": "none"},
        "loss": {"name": "scbce", "label_smoothing": 0.0},
        "optim": {"lr": 1e-4, "batch_size": 512, "schedule": "constant", "weight_decay": 0.0},
        "trainer": {"max_epochs": 100, "early_stop_patience": 5, "early_stop_min_delta": 0.001,
                    "precision": "32-true"},
        "data": {"augment": "none"},
    }  # fmt: skip
    base = ShippedModel(
        name="cvrp20_reference/ec_scbce", problem="cvrp", customers=20, dataset=dataset,
        data_version=2, weights="float16", test_macro_f1=0.8834, run_id="abc",
        shard_macro_f1={"shard-000000.tar": 0.9}, train_routes=32000, epochs=12, recipe=recipe,
        training={"per_class_f1": {"route_length": 0.91, "capacity": 0.85},
                  "train_seconds": 5400.0, "hardware": "CPU X"},
    )  # fmt: skip
    return replace(base, **changes)


def test_the_card_sets_the_model_beside_the_papers_figure():
    """CVRP-20 EC_scbce: the paper's 90.5 % beside the model's, then each class's F1."""
    card = model_card(record())
    assert (
        "| test macro-F1, actual routes (whole split, shipped weights) | 88.34 % | 90.5 % |" in card
    )
    assert "| F1 of `capacity` (test, the weights as trained) | 85.0 % | — |" in card
    assert "`shard-000000.tar` 90.00 %" in card


def test_the_card_names_the_label_rule_and_the_training_size():
    """The reference kept rule is named, and 32K of 128K training instances is said."""
    card = model_card(record())
    assert "label rule: CVRP kept set `fits` (the reference code's)" in card
    assert "(seed 7); the model saw the first 32000." in card
    assert "the model saw" not in model_card(record(train_routes=128000))


def test_the_card_gives_the_recipe_from_the_resolved_config():
    """Learning rate, batch, dropout, stopping rule and time come from the record."""
    card = model_card(record())
    assert "learning rate 0.0001, batch 512" in card and "dropout 0.1" in card
    assert "early stop after 5 without a 0.1 pp gain" in card
    assert "Ran 12 epochs; 1.5 h of training on CPU X. Run `abc`." in card
    assert "Recipe: not recorded" in model_card(record(recipe={}))


def test_the_training_summary_takes_the_kept_epoch_from_the_history(tmp_path):
    """A run with a history gives its kept epoch and both figures; one without, neither."""
    with_history = training_summary(run_dir(tmp_path / "a", "ec_ce", HISTORY))
    assert (with_history["kept_epoch"], with_history["train_macro_f1"]) == (3, 0.93)
    assert "kept_epoch" not in training_summary(run_dir(tmp_path / "b", "ec_ce"))
    card = model_card(record(training=with_history))
    assert "the kept checkpoint (epoch 3) scored 93.0 % training macro-F1" in card


@pytest.mark.parametrize("name", shipped_names())
def test_each_committed_card_is_what_its_model_json_makes(name):
    """A committed card edited by hand, or a model.json changed without its card, fails."""
    folder = shipped_dir(name)
    shipped = ShippedModel(**json.loads((folder / MODEL_JSON).read_text()))
    assert (Path(folder) / "README.md").read_text() == model_card(shipped)
    assert asdict(shipped)["training"], "model.json keeps no training summary"
