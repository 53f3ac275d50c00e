"""The callback that records every epoch's figures of a training run, kept across resumes.

``pipeline.training.run_record.read_history`` reads them back (without Lightning).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from lightning.pytorch.callbacks import Callback

from pipeline.training.run_record import HISTORY
from rex.atomic import write_atomic


class EpochHistory(Callback):
    """Training and validation loss and macro-F1, learning rate and seconds of every epoch.

    The rows live in the checkpoint (a callback's ``state_dict``), so a resumed run
    keeps the epochs it ran before; after each epoch they are written to
    ``RUN_DIR/history.json`` (atomically), where the experiment job reads a run's
    progress (epoch, validation macro-F1, ETA) while it trains.

    Parameters
    ----------
    run_dir : path
        Where ``history.json`` goes.
    max_epochs : int
        Written beside the rows: what an ETA counts down to.
    clock : EpochClock
        Whose last epoch seconds each row records.
    """

    def __init__(self, run_dir: str | os.PathLike, max_epochs: int, clock) -> None:
        self.path = Path(run_dir) / HISTORY
        self.max_epochs = max_epochs
        self.clock = clock
        self.rows: list[dict] = []

    def on_validation_end(self, trainer, pl_module) -> None:
        if trainer.sanity_checking:
            return
        row = {"epoch": trainer.current_epoch + 1}
        for stage in ("train", "val"):
            loss = pl_module.epoch_loss.get(stage)
            f1 = pl_module.results.get(stage, {}).get("macro_f1")
            row[f"{stage}_loss"] = None if loss is None else _finite(float(loss))
            row[f"{stage}_macro_f1"] = None if f1 is None else _finite(float(f1))
        optimizers = trainer.optimizers
        row["lr"] = float(optimizers[0].param_groups[0]["lr"]) if optimizers else None
        row["seconds"] = self.clock.seconds[-1] if self.clock.seconds else None
        # a resumed epoch is run again: the newest figures of an epoch replace the older
        self.rows = [r for r in self.rows if r["epoch"] != row["epoch"]] + [row]
        self.write()

    def write(self) -> None:
        """Write ``history.json`` atomically."""
        payload = {"max_epochs": self.max_epochs, "epochs": self.rows}
        write_atomic(self.path, json.dumps(payload, indent=1) + "\n")

    def state_dict(self) -> dict:
        return {"rows": list(self.rows)}

    def load_state_dict(self, state_dict: dict) -> None:
        self.rows = list(state_dict.get("rows", []))


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None
