"""Checkpoints inside an epoch, so a run killed mid-epoch loses minutes, not the epoch.

At N = 50 one epoch of 128K routes is 16 to 36 minutes of a CPU core; a run killed between
two epoch ends (a reboot, a node taken back, the end of a working day) used to start that
epoch again. :class:`IntervalCheckpoint` writes ``last.ckpt`` every few minutes of training.
The place in the epoch's shuffle travels in the checkpoint with the train loader's state
(:class:`~pipeline.training.data.ResumableLoader`), and the epoch's running training figures
with the module's, so the resumed run trains the very batches that were left, to the weights
and the curve of a run never stopped.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from lightning.pytorch.callbacks import Callback

from rex.atomic import temporary_path


class IntervalCheckpoint(Callback):
    """Save the whole training state to ``path`` every ``minutes`` of training.

    Parameters
    ----------
    path : path
        The checkpoint a rerun resumes from (the run's ``checkpoints/last.ckpt``); written
        through a temporary file and a rename, so a kill while saving leaves the previous one.
    minutes : float
        Training minutes between two saves. The epoch's last batch is left to the epoch-end
        checkpoint that follows it.
    """

    def __init__(self, path: str | os.PathLike, minutes: float) -> None:
        self.path = Path(path)
        self.seconds = 60.0 * minutes
        self._since = time.monotonic()

    def on_train_epoch_start(self, trainer, pl_module) -> None:
        self._since = time.monotonic()

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx) -> None:
        if time.monotonic() - self._since < self.seconds:
            return
        if batch_idx + 1 >= trainer.num_training_batches:
            return  # the epoch ends here: its own checkpoint comes after validation
        # Lightning writes to a path, not a handle: rex.atomic's temporary name and rename
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = temporary_path(self.path)
        try:
            trainer.save_checkpoint(tmp)
            os.replace(tmp, self.path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        self._since = time.monotonic()
