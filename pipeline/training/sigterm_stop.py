"""SIGTERM during the epochs ends training at the next batch end, never inside a library call.

A signal handler that raises runs at whatever instant the signal arrives: inside MLflow's
SQL fetch it leaves SQLAlchemy to log a traceback as it closes its cursor, and may leave the
store locked. Within :func:`~rex.stopping.sigterm_noted` the signal only sets a flag, which
:class:`StopAtBatchEnd` reads at each batch end and answers with Lightning's own
``SIGTERMException``: Lightning then marks the run failed and tears down as it does for the
SIGTERM it sees itself.
"""

from __future__ import annotations

from lightning.pytorch.callbacks import Callback
from lightning.pytorch.utilities.exceptions import SIGTERMException

from rex.stopping import SigtermNote


class StopAtBatchEnd(Callback):
    """Raise ``SIGTERMException`` at the first training or validation batch end after
    ``note`` received SIGTERM."""

    def __init__(self, note: SigtermNote) -> None:
        self.note = note

    def _stop_if_noted(self) -> None:
        if self.note.received:
            self.note.received = False  # acted on: sigterm_noted raises nothing more after it
            raise SIGTERMException

    def on_train_batch_end(self, *args, **kwargs) -> None:
        self._stop_if_noted()

    def on_validation_batch_end(self, *args, **kwargs) -> None:
        self._stop_if_noted()
