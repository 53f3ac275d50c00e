"""One line per epoch on stderr, in place of Lightning's progress bars."""

from __future__ import annotations

import sys
from typing import TextIO

from lightning.pytorch.callbacks import Callback


class EpochLine(Callback):
    """Print each finished epoch's figures as one line, read from the run's history.

    Progress bars redraw in place, which a log file or a CI console turns into pages of
    interleaved bars; one line per epoch reads the same on a terminal and in a log.

    Parameters
    ----------
    history : EpochHistory
        The callback whose newest row is printed; it must run before this one.
    stream : file, optional
        Where the lines go (standard error by default).
    """

    def __init__(self, history, stream: TextIO | None = None) -> None:
        self.history = history
        self.stream = stream

    def on_validation_end(self, trainer, pl_module) -> None:
        if trainer.sanity_checking or not self.history.rows:
            return
        print(epoch_line(self.history.rows[-1], self.history.max_epochs),
              file=self.stream or sys.stderr, flush=True)  # fmt: skip


def epoch_line(row: dict, max_epochs: int) -> str:
    """``epoch 3/15: train loss 0.612, val loss 0.580, val macro-F1 72.4 % (2.1 s)``."""
    parts = []
    for key, label in (("train_loss", "train loss"), ("val_loss", "val loss")):
        if row.get(key) is not None:
            parts.append(f"{label} {row[key]:.3f}")
    if row.get("val_macro_f1") is not None:
        parts.append(f"val macro-F1 {100 * row['val_macro_f1']:.1f} %")
    seconds = f" ({row['seconds']:.1f} s)" if row.get("seconds") is not None else ""
    return f"epoch {row['epoch']}/{max_epochs}: " + ", ".join(parts) + seconds
