"""Lightning's MLflow logger, except that marking a run failed cannot mask why it failed.

Lightning calls ``logger.finalize("failed")`` while it handles whatever stopped
training (a crash, Ctrl-C). A Ctrl-C that lands inside an MLflow write can leave
the SQLite store locked (MLflow rolls back on Exception, not on KeyboardInterrupt):
MLflow then logs the lock error with a traceback and raises it, and that error
replaces the one being handled (seen in about 1 of 4 interrupted test runs).
"""

from __future__ import annotations

import logging
import sys

from lightning.pytorch.loggers import MLFlowLogger
from mlflow.exceptions import MlflowException

# MLflow logs a failed SQLAlchemy write here, traceback included, before it raises
STORE_LOG = "mlflow.store.db.utils"


class FailSafeMLFlowLogger(MLFlowLogger):
    """:class:`MLFlowLogger` whose ``finalize("failed")`` never raises.

    If the store refuses the status the run stays RUNNING, which a rerun of the
    same command resumes as it would a FAILED one; one line says so.
    """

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
