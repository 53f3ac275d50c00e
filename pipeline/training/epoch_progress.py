"""Where a training is inside its current epoch, for a status read while it runs.

``history.json`` gains a row only when an epoch ends, and at N = 50 an epoch is 16 to 36
minutes of a CPU core: a first epoch would show nothing for half an hour.
:class:`EpochProgress` keeps ``progress.json`` (:data:`PROGRESS`) in the run directory: the
epoch being trained, the batches done of its batches and the seconds per batch so far, so
the experiment's ``--status`` (which reads files only, without torch) can say how far the
epoch is and when it ends.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from lightning.pytorch.callbacks import Callback

from pipeline.training.run_record import PROGRESS
from rex.atomic import write_atomic


class EpochProgress(Callback):
    """Write the current epoch's place to ``run_dir/progress.json`` every ``seconds``.

    Parameters
    ----------
    run_dir : path
        The run's directory.
    max_epochs : int
        The run's epoch limit, written beside the place.
    seconds : float
        Seconds between two writes (a write is a small JSON file).
    """

    def __init__(self, run_dir: str | os.PathLike, max_epochs: int, seconds: float = 30.0):
        self.path = Path(run_dir) / PROGRESS
        self.max_epochs = max_epochs
        self.seconds = seconds
        self._first: tuple[float, int] | None = None  # (time, batches done) at its first batch here
        self._written = 0.0

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        # the pace is measured from this epoch's first batch in this process: at the epoch's
        # start Lightning's batch count still holds the last epoch's (it is reset after this
        # hook), and a resumed epoch starts with the batches its checkpoint had done
        self._first = None
        self._written = 0.0

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        now = time.monotonic()
        done = _batches_done(trainer)
        if self._first is None:
            self._first = (now, done)
        if now - self._written < self.seconds:
            return
        self._written = now
        started, done_then = self._first
        per_batch = (now - started) / (done - done_then) if done > done_then else None
        payload = {
            "epoch": trainer.current_epoch + 1,  # 1-based, as history.json's rows
            "max_epochs": self.max_epochs,
            "batches": done,
            "of": int(trainer.num_training_batches),
            "seconds_per_batch": per_batch,
            "time": time.time(),
        }
        write_atomic(self.path, json.dumps(payload) + "\n")


def _batches_done(trainer) -> int:
    """Batches trained in the current epoch, a resumed epoch's earlier ones included."""
    return int(trainer.fit_loop.epoch_loop.batch_progress.current.processed)
