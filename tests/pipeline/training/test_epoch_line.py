"""The one line a training prints per epoch."""

from __future__ import annotations

import pytest

pytest.importorskip("lightning")

from pipeline.training.epoch_line import epoch_line


def test_an_epoch_line_gives_losses_percent_and_seconds():
    """Losses to three places, macro-F1 in per cent, the epoch's seconds."""
    row = {
        "epoch": 3,
        "train_loss": 0.6123,
        "val_loss": 0.58,
        "val_macro_f1": 0.7244,
        "seconds": 2.06,
    }
    assert epoch_line(row, 15) == (
        "epoch 3/15: train loss 0.612, val loss 0.580, val macro-F1 72.4 % (2.1 s)"
    )


def test_figures_an_epoch_lacks_are_left_out():
    """A first epoch without a validation score says what it has, nothing made up."""
    row = {"epoch": 1, "train_loss": 1.0, "val_loss": None, "val_macro_f1": None, "seconds": None}
    assert epoch_line(row, 2) == "epoch 1/2: train loss 1.000"
