"""Lightning's MLflow logger, except that marking a run failed cannot mask why it failed.

Lightning calls ``logger.finalize("failed")`` while it handles whatever stopped
training (a crash, Ctrl-C). A Ctrl-C that lands inside an MLflow write can leave
the SQLite store locked (MLflow rolls back on Exception, not on KeyboardInterrupt):
MLflow then logs the lock error with a traceback and raises it, and that error
would replace the one being handled. The errors a stop caused inside the store's
code (Ctrl-C, or SIGTERM after the epochs, where it still raises at once) are the
job's to report in its one line, so their logged tracebacks are dropped.
"""

from __future__ import annotations

import logging
import sys

from lightning.pytorch.loggers import MLFlowLogger
from mlflow.exceptions import MlflowException

from rex.stopping import Stopped

# MLflow logs a failed SQLAlchemy write here, traceback included, before it raises
STORE_LOG = "mlflow.store.db.utils"
# SQLAlchemy logs the cursor it could not close after a write that Ctrl-C broke off
SQL_LOG = "sqlalchemy"


def caused_by_a_stop(exc: BaseException | None) -> bool:
    """Whether a KeyboardInterrupt or a SIGTERM's :class:`~rex.stopping.Stopped` is ``exc``
    or in its chain of causes and contexts."""
    pending, seen = [exc], set()
    while pending:
        exc = pending.pop()
        if exc is None or id(exc) in seen:
            continue
        if isinstance(exc, KeyboardInterrupt | Stopped):
            return True
        seen.add(id(exc))
        pending += [exc.__cause__, exc.__context__]
    return False


class StopAftermath(logging.Filter):
    """Drops log records of errors a stop caused: the job reports the stop itself."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not (record.exc_info and caused_by_a_stop(record.exc_info[1]))


_AFTERMATH = StopAftermath()


class FailSafeMLFlowLogger(MLFlowLogger):
    """:class:`MLFlowLogger` whose ``finalize("failed")`` never raises.

    If the store refuses the status the run stays RUNNING, which a rerun of the
    same command resumes as it would a FAILED one; one line says so.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        for name in (SQL_LOG, STORE_LOG):
            if _AFTERMATH not in logging.getLogger(name).filters:
                logging.getLogger(name).addFilter(_AFTERMATH)

    def finalize(self, status: str = "success") -> None:
        if status != "failed":
            super().finalize(status)
            return
        store_log = logging.getLogger(STORE_LOG)
        level = store_log.level
        store_log.setLevel(logging.CRITICAL)  # our one line below says it instead
        try:
            super().finalize(status)
        except MlflowException as exc:
            root = exc  # MLflow wraps SQLAlchemy's error, which wraps the driver's
            while root.__cause__ is not None:
                root = root.__cause__
            print(
                f"train: the MLflow run {self.run_id} stays RUNNING, not marked failed "
                f"({type(root).__name__}: {root})",
                file=sys.stderr,
            )
        finally:
            store_log.setLevel(level)
