"""The Lightning module's optimiser: the paper's Adam, or AdamW when weight decay is asked for."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from pipeline.training.module import EdgeClassifierModule  # noqa: E402

MODEL = {"problem": "tsptw", "hidden": 8, "heads": 2, "feedforward": 8}


def test_no_weight_decay_is_plain_adam():
    """weight_decay 0 (the default, the paper's) builds torch's Adam without decay."""
    optimizer = EdgeClassifierModule(MODEL, {"name": "ce"}, lr=1e-3).configure_optimizers()
    assert type(optimizer) is torch.optim.Adam
    assert optimizer.defaults["weight_decay"] == 0


def test_weight_decay_is_adamw_with_that_decay_and_is_described():
    """weight_decay 0.01: AdamW (decoupled) of that strength, and the tracked parameters say so."""
    module = EdgeClassifierModule(MODEL, {"name": "ce"}, lr=1e-3, weight_decay=0.01)
    optimizer = module.configure_optimizers()
    assert type(optimizer) is torch.optim.AdamW
    assert optimizer.defaults["weight_decay"] == 0.01
    assert module.describe()["weight_decay"] == 0.01
