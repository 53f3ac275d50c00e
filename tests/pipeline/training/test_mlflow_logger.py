"""The MLflow logger's filter drops exactly the log records of errors a Ctrl-C caused."""

from __future__ import annotations

import logging
import sys

import pytest

from pipeline.training.mlflow_logger import CtrlCAftermath

pytestmark = pytest.mark.mlflow


def record_of(exc: BaseException) -> logging.LogRecord:
    return logging.LogRecord("sqlalchemy", logging.ERROR, __file__, 1, "Error closing cursor",
                             None, (type(exc), exc, None))  # fmt: skip


def test_an_error_raised_while_handling_ctrl_c_is_dropped():
    """An error whose context is a KeyboardInterrupt is not logged; any other error is."""
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise OSError("closing the cursor failed")  # noqa: B904 (its context is the point)
    except OSError:
        caused = sys.exc_info()[1]
    keep = CtrlCAftermath()
    assert keep.filter(record_of(caused)) is False
    assert keep.filter(record_of(OSError("disk full"))) is True
    plain = logging.LogRecord("sqlalchemy", logging.INFO, __file__, 1, "BEGIN", None, None)
    assert keep.filter(plain) is True
