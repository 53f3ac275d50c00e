"""The MLflow logger's filter drops exactly the log records of errors a stop caused."""

from __future__ import annotations

import logging
import sys

import pytest

from pipeline.training.mlflow_logger import StopAftermath
from rex.stopping import Stopped

pytestmark = pytest.mark.mlflow


def record_of(exc: BaseException) -> logging.LogRecord:
    return logging.LogRecord("sqlalchemy", logging.ERROR, __file__, 1, "Error closing cursor",
                             None, (type(exc), exc, None))  # fmt: skip


@pytest.mark.parametrize("stop", [KeyboardInterrupt, Stopped])
def test_an_error_raised_while_handling_a_stop_is_dropped(stop):
    """An error whose context is Ctrl-C or SIGTERM's Stopped is not logged; any other is."""
    try:
        try:
            raise stop
        except stop:
            raise OSError("closing the cursor failed")  # noqa: B904 (its context is the point)
    except OSError:
        caused = sys.exc_info()[1]
    keep = StopAftermath()
    assert keep.filter(record_of(caused)) is False
    assert keep.filter(record_of(OSError("disk full"))) is True
    plain = logging.LogRecord("sqlalchemy", logging.INFO, __file__, 1, "BEGIN", None, None)
    assert keep.filter(plain) is True
